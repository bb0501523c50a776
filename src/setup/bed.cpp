#include "setup/bed.hpp"

#include <algorithm>
#include <cmath>

#include "core/random.hpp"

namespace chute {

double rough_bed_max_spacing(double R, double R_S) { return 2.0 * std::sqrt(R * R_S + R_S * R_S); }

namespace {

// Centres 0 = x_0 < x_1 < ... on y = 0, with L = max(L0, x_last + 2 R_S) in [L0, L0 + R_S).
// x_last is the last centre below L0 - R_S, so the closing gap L - x_last lies in
// [2 R_S, 3 R_S] for the smooth bed. A rough bed must also keep the closing gap within its
// spacing interval: when the walk jumps past [L0 - b, L0 - R_S), the last spacing is redrawn
// inside that window (it is non-empty whenever b - R_S > 2 R_S, i.e. R_S < 0.8 R).
Chute fit_bed(double L0, double R_S, double min_spacing, double max_spacing, Random* rng) {
  Chute chute;
  std::vector<double>& xs = chute.bed.x;
  const double last_allowed = L0 - R_S;
  xs.push_back(0.0);
  for (;;) {
    const double spacing = rng ? rng->uniform(min_spacing, max_spacing) : min_spacing;
    if (xs.back() + spacing >= last_allowed) break;
    xs.push_back(xs.back() + spacing);
  }
  if (rng && xs.back() < L0 - max_spacing) {
    const double lo = std::max(min_spacing, L0 - max_spacing - xs.back());
    const double hi = std::min(max_spacing, last_allowed - xs.back());
    xs.push_back(xs.back() + rng->uniform(lo, hi));
  }
  chute.length = std::max(L0, xs.back() + min_spacing);
  chute.bed.y.assign(xs.size(), 0.0);
  chute.bed.radius.assign(xs.size(), R_S);
  return chute;
}

}  // namespace

Chute build_chute(const Scene& scene) {
  const double R = scene.particles.radius;
  const double L0 = scene.chute.length_R * R;
  const double R_S = scene.bed.radius_ratio * R;
  switch (scene.bed.type) {
    case BedType::smooth:
      return fit_bed(L0, R_S, 2 * R_S, 2 * R_S, nullptr);
    case BedType::rough: {
      Random rng(scene.seed, kStreamRoughBed);
      return fit_bed(L0, R_S, 2 * R_S, rough_bed_max_spacing(R, R_S), &rng);
    }
    case BedType::flat:
    case BedType::none:
      break;
  }
  Chute chute;
  chute.length = L0;
  return chute;
}

}  // namespace chute
