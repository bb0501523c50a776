#pragma once
// Verlet neighbour list with a skin: the candidate pairs within r_i + r_j + skin, found with the
// cell list and kept until some disc has moved more than skin/2 since the build. Then no contact
// can be missed: two discs that touch now were closer than r_i + r_j + skin at the build
// (each moved less than skin/2). The check runs on the positions every force evaluation sees,
// so it holds for predicted (Gear) states too.

#include <cstdint>
#include <vector>

#include "kernel/cell_list.hpp"
#include "core/discs.hpp"

namespace chute {

// The displacement test of one disc since the build: beyond skin/2 (limit_sq = skin^2/4) along
// the wrapped x, or not finite (NaN counts as far: the guards then see it).
[[gnu::always_inline]] inline bool moved_beyond(double x, double y, double x0, double y0, double length, double limit_sq) {
  const double half = 0.5 * length;
  double dx = x - x0;
  dx = dx > half ? dx - length : (dx < -half ? dx + length : dx);  // wrapped x: |dx| < L
  const double dy = y - y0;
  return !(dx * dx + dy * dy <= limit_sq);
}

struct CandidatePair {
  std::uint32_t i;  // flow disc
  std::uint32_t j;  // pairs(): a flow disc, j > i; bed_pairs(): a bed disc's index
};

class NeighbourList {
 public:
  // contact_reach: the largest scale (r_i + r_j); skin: extra distance kept in the list. A pair
  // is kept within scale (r_i + r_j) + skin (scale 1: contacts; lambda/2: the cluster rule).
  // max_lag: flow pairs with j - i beyond it go to far_pairs() (see there); the default keeps
  // them all in pairs().
  static constexpr std::uint32_t kNoLag = 0xffffffffu;
  NeighbourList(double contact_reach = 0, double skin = 0, double radius_scale = 1.0, std::uint32_t max_lag = kNoLag)
      : reach_(contact_reach), skin_(skin), scale_(radius_scale), max_lag_(max_lag) {}

  // Rebuilds when needed; true if it did. `length` is the periodic chute length.
  bool update(const Discs& d, const BedDiscs& bed, double length);
  // True when update() would rebuild (some disc moved more than skin/2 since the last build).
  bool moved_too_far(const Discs& d, double length) const;
  // Rebuilds now, for a caller that ran the displacement test itself (fused into its own pass
  // over the discs; see moved_too_far for the test).
  void rebuild(const Discs& d, const BedDiscs& bed, double length) { build(d, bed, length); }
  // Flow-flow and flow-bed candidates apart, so the force loop over each has no branch on the
  // partner's kind; both sorted by i (then j), so the loop streams through the discs in memory
  // order and reads each disc's neighbours from nearby cache lines.
  const std::vector<CandidatePair>& pairs() const { return pairs_; }
  const std::vector<CandidatePair>& bed_pairs() const { return bed_pairs_; }
  // Flow pairs whose indices lie more than max_lag apart (across the periodic seam, mostly),
  // also sorted by i. Without them, pairs() only ever reaches lag() discs ahead of i: a force
  // loop can follow the integrator's pass over the discs that closely, while both are in cache.
  const std::vector<CandidatePair>& far_pairs() const { return far_pairs_; }
  std::uint32_t lag() const { return lag_; }  // the largest j - i in pairs()
  const std::vector<double>& origin_x() const { return x0_; }
  const std::vector<double>& origin_y() const { return y0_; }
  // Rebuilds the list as it was built at positions (x0, y0) of discs like `d` (a resume).
  void rebuild_at(const Discs& d, const std::vector<double>& x0, const std::vector<double>& y0, const BedDiscs& bed,
                  double length);
  long builds() const { return builds_; }
  // Threads for the builds (1: none; none below threaded_from discs); any count builds the
  // same list (build()).
  void set_threads(int threads, std::size_t threaded_from = kThreadedFromDiscs) {
    threads_ = threads < 1 ? 1 : threads;
    threaded_from_ = threaded_from;
  }
  std::size_t occupied_cells() const { return occupied_cells_; }  // at the last build
  double skin() const { return skin_; }

 private:
  void build(const Discs& d, const BedDiscs& bed, double length);

  double reach_, skin_, scale_;
  std::uint32_t max_lag_, lag_ = 0;
  CellList cells_;
  std::vector<CandidatePair> pairs_, far_pairs_, bed_pairs_;
  std::vector<double> x0_, y0_;
  long builds_ = 0;
  int threads_ = 1;
  std::size_t threaded_from_ = kThreadedFromDiscs;
  std::size_t occupied_cells_ = 0;
};

}  // namespace chute
