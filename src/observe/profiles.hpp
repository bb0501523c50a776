#pragma once
// Height-binned profiles (paper figs. 5-7, 9-11, 14-16): density, mean velocity, granular
// temperature and cluster density as functions of the height h above the bed's centre line.
// Pure accumulation over frames; no I/O. Bins are [k w, (k + 1) w) for k = 0 .. bins-1.

#include <cstdint>
#include <vector>

#include "core/discs.hpp"

namespace chute {

// Area of a disc of radius r centred at height yc that lies inside the slab y0 <= y < y1:
// the difference of two circular-segment areas (the exact intersection, not a centre count).
double disc_slab_area(double r, double yc, double y0, double y1);

// Sums over the frames of one averaging window; divide by `samples` for the window means.
struct ProfileSums {
  long samples = 0;
  long first_step = 0, last_step = 0;
  double first_time = 0, last_time = 0;
  std::vector<double> covered_area;  // sum of disc-slab intersection areas, m^2
  std::vector<double> count;         // disc centres in the bin
  std::vector<double> vx, vy, vx2, vy2;  // sums over the centres in the bin
  std::vector<double> cluster_members;   // centres in the bin that belong to a cluster
  long above_top = 0;                // centres above the last bin (summed over samples)
};

// Window means of one profile record, one value per bin. NaN where no centre fell in a bin.
struct ProfileMeans {
  std::vector<double> area_fraction;    // covered area / (L w), exact disc-slab intersection
  std::vector<double> number_density;   // centres per m^2: count / (L w)
  std::vector<double> mean_count;       // centres per bin per frame
  std::vector<double> velocity_x;       // m/s, mean over centres (pooled over the window)
  std::vector<double> velocity_y;       // m/s
  std::vector<double> temperature;      // m^2/s^2: (var vx + var vy) / 2 over the pooled centres
  std::vector<double> cluster_density;  // fraction of the bin's centres that belong to a cluster
};

class ProfileAccumulator {
 public:
  ProfileAccumulator(double bin_width, long bins, double chute_length);

  // Adds one frame. `in_cluster` (size n, or empty when clusters are not tracked) marks the
  // discs that belong to a cluster.
  void add(const Discs& d, long step, double time, const std::vector<std::uint8_t>& in_cluster);
  const ProfileSums& sums() const { return sums_; }
  ProfileMeans means() const;
  void reset();

  std::vector<double> bin_edges() const;
  long bins() const { return bins_; }

 private:
  double width_;
  long bins_;
  double length_;
  ProfileSums sums_;
};

}  // namespace chute
