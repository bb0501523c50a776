#pragma once
// Small builders shared by the physics tests: scenes as plain structs, no YAML involved.

#include <cmath>
#include <string>

#include "setup/bed.hpp"
#include "core/discs.hpp"
#include "run/engine.hpp"
#include "core/scene.hpp"

namespace chute::testing {

// A periodic box with no bed and no gravity, the paper's contact constants.
inline Scene free_box_scene(double length = 400.0, double radius = 10.0) {
  Scene s;
  s.chute.gravity = 0;
  s.chute.angle_deg = 0;
  s.particles.radius = radius;
  s.chute.length_R = length / radius;
  s.bed.type = BedType::none;
  s.integration.dt = 1e-4;
  return s;
}

inline Discs discs_of(std::size_t n, double radius, double mass, double inertia_factor = 0.5) {
  Discs d;
  d.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    d.radius[i] = radius;
    d.mass[i] = mass;
    d.inertia[i] = inertia_factor * mass * radius * radius;
  }
  return d;
}

inline Chute bedless_chute(double length) {
  Chute c;
  c.length = length;
  return c;
}

inline double unwrapped_x(const Discs& d, std::size_t i, double length) {
  return d.x[i] + static_cast<double>(d.image[i]) * length;
}

}  // namespace chute::testing
