#include "setup/bed.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/errors.hpp"
#include "core/format.hpp"
#include "core/random.hpp"
#include "setup/budget.hpp"

namespace chute {

double rough_bed_max_spacing(double R, double R_S) { return 2.0 * std::sqrt(R * R_S + R_S * R_S); }

double requested_length(const Scene& scene) {
  const double L0 = scene.chute.length_R * scene.particles.radius;
  if (!std::isfinite(L0))
    throw SceneError("chute.length_R", 0,
                     "chute.length_R = " + brief(scene.chute.length_R) + " with particles.radius = " +
                         brief(scene.particles.radius) + " m: the chute length " + brief(L0) +
                         " m is not a finite number; valid: length_R * radius < 1.8e308 m");
  return L0;
}

namespace {

// The spacing interval of the bed's centres; nullopt for the beds without discs.
struct BedWalk {
  double L0, R_S, min_spacing, max_spacing;
  bool rough;
};

std::optional<BedWalk> bed_walk(const Scene& scene) {
  const double R = scene.particles.radius;
  const double R_S = scene.bed.radius_ratio * R;
  const double L0 = requested_length(scene);
  switch (scene.bed.type) {
    case BedType::smooth:
      return BedWalk{L0, R_S, 2 * R_S, 2 * R_S, false};
    case BedType::rough:
      return BedWalk{L0, R_S, 2 * R_S, rough_bed_max_spacing(R, R_S), true};
    case BedType::flat:
    case BedType::none:
      break;
  }
  return std::nullopt;
}

// Visits the centres 0 = x_0 < x_1 < ... on y = 0 in order and returns the fitted length
// L = max(L0, x_last + 2 R_S) in [L0, L0 + R_S). x_last is the last centre below L0 - R_S, so
// the closing gap L - x_last lies in [2 R_S, 3 R_S] for the smooth bed. A rough bed must also
// keep the closing gap within its spacing interval: when the walk jumps past [L0 - b, L0 - R_S),
// the last spacing is redrawn inside that window (it is non-empty whenever b - R_S > 2 R_S,
// i.e. R_S < 0.8 R). build_chute and measure_bed both walk here, so they cannot disagree.
template <class Visit>
double walk_bed(const BedWalk& w, std::uint64_t seed, Visit&& visit) {
  std::optional<Random> rng;
  if (w.rough) rng.emplace(seed, kStreamRoughBed);
  const double last_allowed = w.L0 - w.R_S;
  double x = 0.0;
  visit(x);
  for (;;) {
    const double spacing = rng ? rng->uniform(w.min_spacing, w.max_spacing) : w.min_spacing;
    if (x + spacing >= last_allowed) break;
    x = x + spacing;
    visit(x);
  }
  if (rng && x < w.L0 - w.max_spacing) {
    const double lo = std::max(w.min_spacing, w.L0 - w.max_spacing - x);
    const double hi = std::min(w.max_spacing, last_allowed - x);
    x = x + rng->uniform(lo, hi);
    visit(x);
  }
  return std::max(w.L0, x + w.min_spacing);
}

}  // namespace

double bed_disc_bound(const Scene& scene) {
  const auto w = bed_walk(scene);
  return w ? std::floor(w->L0 / w->min_spacing) + 2 : 0.0;
}

Chute build_chute(const Scene& scene) {
  check_bed_fits(scene);  // before the first disc: a length of 1e9 R must fail at once
  Chute chute;
  const auto w = bed_walk(scene);
  if (!w) {
    chute.length = requested_length(scene);
    return chute;
  }
  std::vector<double>& xs = chute.bed.x;
  // Reserved, not grown: growing by doubling would briefly hold three times the bed.
  xs.reserve(static_cast<std::size_t>(bed_disc_bound(scene)));
  chute.length = walk_bed(*w, scene.seed, [&](double x) { xs.push_back(x); });
  chute.bed.y.assign(xs.size(), 0.0);
  chute.bed.radius.assign(xs.size(), w->R_S);
  return chute;
}

BedSize measure_bed(const Scene& scene) {
  check_bed_fits(scene);  // the walk takes as long as the bed is long: only a bed that fits
  BedSize size;
  const auto w = bed_walk(scene);
  if (!w) {
    size.length = requested_length(scene);
    return size;
  }
  size.length = walk_bed(*w, scene.seed, [&](double) { ++size.discs; });
  return size;
}

}  // namespace chute
