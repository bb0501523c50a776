#include "setup/pile.hpp"

#include <cmath>
#include <cstdio>

#include "core/contact_laws.hpp"
#include "core/errors.hpp"
#include "core/format.hpp"
#include "core/radius_maths.hpp"

namespace chute {


double normal_gravity(const Scene& s) {
  return (s.effects.gravity ? s.chute.gravity : 0.0) * std::cos(s.chute.angle_deg * M_PI / 180.0);
}

double weight_overlap_ratio(double discs, double length, const Scene& s) {
  const double R = s.particles.radius;
  const double rows = discs * 2.0 * R / length;
  // A radius distribution weighs the mean disc, M <(r/R)^2>: 1 M for discs of one size.
  const double bottom_force = rows * (s.particles.mass * mean_mass_ratio(s)) * normal_gravity(s) / std::sqrt(3.0);
  return elastic_overlap_at(s, bottom_force) / R;
}

double discs_within_weight_overlap(double limit, double length, const Scene& s) {
  const double g_n = normal_gravity(s);
  if (!(g_n > 0) || s.bed.type == BedType::none) return INFINITY;
  const double R = s.particles.radius;
  const double bottom_force = elastic_force_at(s, limit * R);
  const double rows = bottom_force * std::sqrt(3.0) / ((s.particles.mass * mean_mass_ratio(s)) * g_n);
  return rows * length / (2.0 * R);
}

// A pile so deep that its own weight presses the bottom discs into each other beyond the overlap
// guard cannot rest on this chute: the discs cannot be placed without that overlap, and the run
// would stop at the guard once they settle. `key` names what set the count.
void check_pile_fits(const Scene& s, double L, std::size_t n, const std::string& key, const std::string& count_text) {
  const double fit = discs_within_weight_overlap(s.guards.max_overlap, L, s);
  if (static_cast<double>(n) <= fit) return;
  const double R = s.particles.radius;
  throw SceneError(key, 0,
                   count_text + ": too many discs for the chute: settled close-packed on L = " + brief(L / R) +
                       " R they would stand " + brief(static_cast<double>(n) * 2.0 * R / L) +
                       " rows deep, and their weight would press the bottom discs " +
                       brief(weight_overlap_ratio(static_cast<double>(n), L, s)) +
                       " R into each other, beyond guards.max_overlap = " + brief(s.guards.max_overlap) +
                       "; at most " + std::to_string(static_cast<long>(std::floor(fit))) +
                       " discs fit (or lengthen chute.length_R, raise contact.k_N or particles.radius)");
}

}  // namespace chute
