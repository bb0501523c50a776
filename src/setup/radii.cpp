#include "setup/radii.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/radius_maths.hpp"
#include "core/random.hpp"

namespace chute {

namespace {

// One draw of the untruncated law, rejected until it falls within [min, max].
double truncated_draw(const RadiusDistribution& d, Random& rng) {
  for (;;) {
    const double z = rng.normal01();
    const double r = d.law == RadiusLaw::lognormal ? d.median * std::exp(d.sigma * z) : d.mean + d.std * z;
    if (r >= d.min && r <= d.max) return r;
  }
}

std::vector<double> bidisperse(const RadiusDistribution& d, std::size_t n, Random& rng) {
  const double wanted = static_cast<double>(n) * large_number_fraction(d);
  const auto large = std::min(n, static_cast<std::size_t>(std::llround(wanted)));
  std::vector<double> radii(n, d.small);
  std::fill(radii.begin(), radii.begin() + static_cast<std::ptrdiff_t>(large), d.large);
  for (std::size_t i = n; i > 1; --i) std::swap(radii[i - 1], radii[rng.below(i)]);
  return radii;
}

}  // namespace

std::vector<double> draw_radii(const RadiusDistribution& d, std::size_t n, std::uint64_t seed) {
  Random rng(seed, kStreamRadii);
  if (d.law == RadiusLaw::bidisperse) return bidisperse(d, n, rng);
  std::vector<double> radii(n);
  for (double& r : radii) {
    switch (d.law) {
      case RadiusLaw::uniform:
        r = std::min(d.max, rng.uniform(d.min, d.max));  // min + (max - min) u may round up to max
        break;
      case RadiusLaw::normal:
      case RadiusLaw::lognormal:
        r = truncated_draw(d, rng);
        break;
      case RadiusLaw::single:
      case RadiusLaw::bidisperse:
        throw std::logic_error("draw_radii: not a continuous distribution");
    }
  }
  return radii;
}

RadiusSample summarise_radii(const std::vector<double>& radii, const RadiusDistribution& d) {
  RadiusSample s;
  if (radii.empty()) return s;
  const auto [lo, hi] = std::minmax_element(radii.begin(), radii.end());
  s.min = *lo, s.max = *hi;
  double sum = 0, area = 0;
  for (double r : radii) sum += r, area += M_PI * r * r;
  const double n = static_cast<double>(radii.size());
  s.mean = sum / n, s.area = area;
  double squares = 0;
  for (double r : radii) squares += (r - s.mean) * (r - s.mean);
  s.std = radii.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
  if (d.law == RadiusLaw::bidisperse)
    for (double r : radii) ++(r == d.large ? s.large_count : s.small_count);
  return s;
}

}  // namespace chute
