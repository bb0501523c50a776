#pragma once
#include "setup/bed.hpp"
#include "core/discs.hpp"
#include "io/disc_reader.hpp"
#include "core/scene.hpp"

namespace chute {

// Paper §3.1: discs on a randomly disturbed lattice above the bed, apart, at rest; or the
// discs of the file the scene names (CSV or HDF5). Throws SceneError / IoError.
Discs initial_discs(const Scene& scene, double chute_length);

// CSV with a header naming the columns x,y,vx,vy,omega,radius,mass (any order; vx, vy, omega
// optional, radius and mass default to the scene's R and M).
DiscTable read_discs_csv(const std::string& path, const Scene& scene);

}  // namespace chute
