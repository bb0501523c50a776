#pragma once
#include "setup/bed.hpp"
#include "core/discs.hpp"
#include "io/disc_reader.hpp"
#include "core/scene.hpp"
#include "setup/radii.hpp"

namespace chute {

// Paper §3.1: discs on a randomly disturbed lattice above the bed, apart, at rest; or the
// discs of the file the scene names (CSV or HDF5), each checked against the chute and its bed.
// Throws SceneError for what the scene or the file says, IoError when the file cannot be read
// (it is missing, or not a regular file), both before any disc is placed.
Discs initial_discs(const Scene& scene, const Chute& chute);
// The same on a chute of length `chute_length`; a file start rebuilds the scene's bed to check
// its discs against it.
Discs initial_discs(const Scene& scene, double chute_length);

// What `check` prints of the flowing discs. A lattice start is checked as initial_discs checks
// it, arithmetically, without placing a disc; a file start is read (bounded by the file).
struct StartSummary {
  long discs = 0;
  double radius_min = 0, radius_max = 0, mass_min = 0, mass_max = 0;
  bool drawn = false;   // a lattice start with a radius distribution: `sample` is its radii's
  RadiusSample sample;
};

// A flowing disc's mass in 2D scales with its area: m = M (r/R)^2, M = particles.mass being the
// mass of a disc of the reference radius R (docs/guide/scenes.md). For r = R it is M exactly.
inline double disc_mass(const Scene& s, double r) {
  const double q = r / s.particles.radius;
  return s.particles.mass * (q * q);
}
StartSummary start_summary(const Scene& scene, double chute_length);

// CSV with a header naming the columns x,y,vx,vy,omega,radius,mass (any order; vx, vy, omega
// optional, radius and mass default to the scene's R and M). A UTF-8 byte order mark may open it.
DiscTable read_discs_csv(const std::string& path, const Scene& scene);

// The bounds every start disc must keep, as multiples of the chute length L.
inline constexpr double kMaxStartCoordinateL = 1e6;  // |x|, |y| <= 1e6 L
inline constexpr double kMinRadiusL = 1e-9;          // r >= 1e-9 L
inline constexpr double kMaxRadiusL = 0.25;          // r <= L / 4

}  // namespace chute
