#pragma once
// Discs from an HDF5 file, for a start (initial.file): a chute-sim output (the last trajectory
// frame of /particles/flow) or top-level datasets position (N,2), velocity (N,2),
// angular_velocity (N), radius (N), mass (N). Any numeric type is converted to double.

#include <string>
#include <vector>

namespace chute {

struct DiscTable {
  std::vector<double> x, y, vx, vy, omega, radius, mass;
};
DiscTable read_discs_hdf5(const std::string& path);

}  // namespace chute
