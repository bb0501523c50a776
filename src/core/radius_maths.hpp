#pragma once
// The analytic side of a radius distribution (scene key particles.radius): what the loader
// checks and what `check` and the pile estimate use before any disc is drawn. Pure functions;
// the draws themselves are in setup/radii.hpp.

#include <cmath>

#include "core/scene.hpp"

namespace chute {

// Standard normal density and distribution function (Phi from erfc: accurate in both tails).
inline double normal_pdf(double z) { return std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI); }
inline double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// The standardised truncation bounds of a normal or lognormal law: the untruncated variable
// is (r - mean)/std, or (ln r - ln median)/sigma.
struct StandardBounds {
  double lo, hi;
};
inline StandardBounds standard_bounds(const RadiusDistribution& d) {
  if (d.law == RadiusLaw::lognormal)
    return {std::log(d.min / d.median) / d.sigma, std::log(d.max / d.median) / d.sigma};
  return {(d.min - d.mean) / d.std, (d.max - d.mean) / d.std};
}

// Probability that the untruncated normal or lognormal falls within [min, max]: the rejection
// sampler's acceptance rate, so 1 / kept_fraction draws per disc on average (1 for the others).
inline double kept_fraction(const RadiusDistribution& d) {
  if (d.law != RadiusLaw::normal && d.law != RadiusLaw::lognormal) return 1.0;
  const auto [a, b] = standard_bounds(d);
  return normal_cdf(b) - normal_cdf(a);
}

// A bidisperse mix given by the large discs' share of the area (2D "volume") as a share of the
// discs: with n_L large discs of area pi l^2 and n_S small of pi s^2, phi = n_L l^2 /
// (n_L l^2 + n_S s^2), so n_L / n = (phi / l^2) / (phi / l^2 + (1 - phi) / s^2).
inline double large_number_fraction(const RadiusDistribution& d) {
  if (d.fraction_basis == FractionBasis::number) return d.large_fraction;
  const double large = d.large_fraction / (d.large * d.large);
  const double small = (1.0 - d.large_fraction) / (d.small * d.small);
  return large / (large + small);
}

// E[r^2] of the distribution in m^2 (the mean disc area over pi): the pile's weight and depth
// scale with it, since a disc's mass is M (r/R)^2. `R` is the radius of a single-size scene.
// Truncated normal: E[r^2] = var + mean^2 with the truncated mean mu + s (phi(a) - phi(b))/Z and
// variance s^2 (1 + (a phi(a) - b phi(b))/Z - ((phi(a) - phi(b))/Z)^2), Z = Phi(b) - Phi(a).
// Truncated lognormal: E[r^k] = median^k exp(k^2 s^2/2) (Phi(b - k s) - Phi(a - k s)) / Z.
inline double mean_square_radius(const RadiusDistribution& d, double R) {
  switch (d.law) {
    case RadiusLaw::single:
      return R * R;
    case RadiusLaw::uniform:
      return (d.min * d.min + d.min * d.max + d.max * d.max) / 3.0;
    case RadiusLaw::normal: {
      const auto [a, b] = standard_bounds(d);
      const double Z = kept_fraction(d), pa = normal_pdf(a), pb = normal_pdf(b);
      const double mean = d.mean + d.std * (pa - pb) / Z;
      const double var = d.std * d.std * (1.0 + (a * pa - b * pb) / Z - ((pa - pb) / Z) * ((pa - pb) / Z));
      return var + mean * mean;
    }
    case RadiusLaw::lognormal: {
      const auto [a, b] = standard_bounds(d);
      const double s = d.sigma;
      return d.median * d.median * std::exp(2.0 * s * s) * (normal_cdf(b - 2.0 * s) - normal_cdf(a - 2.0 * s)) /
             kept_fraction(d);
    }
    case RadiusLaw::bidisperse: {
      const double f = large_number_fraction(d);
      return (1.0 - f) * d.small * d.small + f * d.large * d.large;
    }
  }
  return R * R;
}

// A disc's mass in 2D scales with its area: m = M (r / R)^2, with M = particles.mass the mass
// of a disc of the reference radius R (the smallest one). The mean mass over M, for estimates.
inline double mean_mass_ratio(const Scene& s) {
  if (s.particles.distribution.is_single()) return 1.0;
  return mean_square_radius(s.particles.distribution, s.particles.radius) / (s.particles.radius * s.particles.radius);
}

}  // namespace chute
