#pragma once
// The flowing discs' radii of a lattice start when particles.radius is a distribution: drawn
// from the scene's seed on their own stream (core/random.hpp, kStreamRadii), disc 0 first, so
// that the same scene gives the same radii on every platform and the lattice's disturbance
// draws are those of a scene of one size.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/scene.hpp"

namespace chute {

// n radii, in m, each in [smallest(), largest()] of the distribution (which must not be single).
// uniform: min + (max - min) u. normal, lognormal: rejection of Box-Muller draws outside
// [min, max] (the loader keeps the acceptance >= 1 %). bidisperse: exactly
// llround(n f) large discs (f the number fraction, core/radius_maths.hpp), at random lattice
// sites by a Fisher-Yates shuffle, so the mix is the fraction asked for, not a coin flip's.
std::vector<double> draw_radii(const RadiusDistribution& distribution, std::size_t n, std::uint64_t seed);

// What `check` prints of a drawn sample.
struct RadiusSample {
  double min = 0, max = 0, mean = 0, std = 0;  // m; std with the n - 1 denominator
  double area = 0;                             // sum of pi r^2, m^2
  long small_count = 0, large_count = 0;       // bidisperse only
};
RadiusSample summarise_radii(const std::vector<double>& radii, const RadiusDistribution& distribution);

}  // namespace chute
