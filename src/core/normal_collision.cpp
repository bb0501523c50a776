#include "core/normal_collision.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/contact_law.hpp"

namespace chute {

namespace {

// The scaled force f(x, x') of each family with k_N = M_eff = v = 1, through the kernel's own law
// types, so that what this file says a law does is what the kernels do.
template <class Normal>
double scaled_force_of(Normal law, double opening_share, double x, double rate) {
  law.opening_share = opening_share;
  return law.force(1.0, x, rate);
}
double scaled_force(NormalFamily family, double c, bool clamp, double opening_share, double x, double rate) {
  switch (family) {
    case NormalFamily::linear:
      return scaled_force_of(LinearNormal{1.0, c, clamp}, opening_share, x, rate);
    case NormalFamily::hertz_tsuji:
      return scaled_force_of(TsujiHertzNormal{1.0, c, clamp}, opening_share, x, rate);
    case NormalFamily::hertz:
      break;
  }
  return scaled_force_of(HertzNormal{1.0, c, clamp}, opening_share, x, rate);
}

}  // namespace

CollisionOutcome dimensionless_collision(NormalFamily family, double c, bool clamp, double opening_share) {
  // The undamped contact lasts pi (linear) or 3.2187 (Hertz) units; damping lengthens it.
  const double h = (family == NormalFamily::linear ? M_PI : 3.2187) / 20000.0;
  const double horizon = 60.0;
  // The force acts from the touch on (x = 0 while closing: the damping's c x' at once), not once
  // apart (x < 0): a step across the end would integrate across that jump, so the steps shrink
  // as they reach it (below), and the end is located inside a step of h / 8^7.
  auto accel = [&](double x, double v) {
    return x > 0 || (x == 0 && v > 0) ? -scaled_force(family, c, clamp, opening_share, std::max(x, 0.0), v) : 0.0;
  };
  double x = 0, v = 1, t = 0, step = h;
  CollisionOutcome out;
  while (t < horizon) {
    const double k1x = v, k1v = accel(x, v);
    const double k2x = v + 0.5 * step * k1v, k2v = accel(x + 0.5 * step * k1x, v + 0.5 * step * k1v);
    const double k3x = v + 0.5 * step * k2v, k3v = accel(x + 0.5 * step * k2x, v + 0.5 * step * k2v);
    const double k4x = v + step * k3v, k4v = accel(x + step * k3x, v + step * k3v);
    const double x1 = x + step / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double v1 = v + step / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (x1 <= 0 && t > 0) {
      if (step > h * 5e-7) {
        step *= 0.125;  // the same state again, in smaller steps up to the end
        continue;
      }
      // The crossing of x = 0 inside [t, t + step] on the cubic Hermite through both ends.
      auto hermite = [&](double s) {
        const double s2 = s * s, s3 = s2 * s;
        return (2 * s3 - 3 * s2 + 1) * x + (s3 - 2 * s2 + s) * step * v + (-2 * s3 + 3 * s2) * x1 +
               (s3 - s2) * step * v1;
      };
      double lo = 0, hi = 1;
      for (int k = 0; k < 60; ++k) {
        const double mid = 0.5 * (lo + hi);
        (hermite(mid) > 0 ? lo : hi) = mid;
      }
      const double s = 0.5 * (lo + hi);
      // Velocity on the same cubic: its derivative.
      const double s2 = s * s;
      const double dxds = (6 * s2 - 6 * s) * x + (3 * s2 - 4 * s + 1) * step * v + (-6 * s2 + 6 * s) * x1 +
                          (3 * s2 - 2 * s) * step * v1;
      out.separates = true;
      out.restitution = -dxds / step;
      out.contact_time = t + s * step;
      return out;
    }
    x = x1, v = v1, t += step;
    out.max_overlap = std::max(out.max_overlap, x);
  }
  out.separates = false;
  out.restitution = 0;
  out.contact_time = std::numeric_limits<double>::infinity();
  return out;
}

double collision_time_scale(NormalFamily family, double k_N, double m_eff, double speed) {
  if (family == NormalFamily::linear) return std::sqrt(m_eff / k_N);
  return std::pow(m_eff / (k_N * std::sqrt(speed)), 0.4);
}

CollisionOutcome collision(NormalFamily family, double k_N, double damping, bool clamp, double m_eff, double speed,
                           double opening_share) {
  const double T = collision_time_scale(family, k_N, m_eff, speed);
  const double c = family == NormalFamily::hertz_tsuji ? damping : damping * T;
  CollisionOutcome out = dimensionless_collision(family, c, clamp, opening_share);
  out.contact_time *= T;
  out.max_overlap *= speed * T;
  return out;
}

double damping_for_restitution(NormalFamily family, double e, bool clamp, double opening_share) {
  if (!(e > 0 && e <= 1)) throw std::domain_error("restitution must lie in (0, 1]");
  if (e == 1) return 0;
  double lo = 0, hi = 1;
  while (dimensionless_collision(family, hi, clamp, opening_share).restitution > e) {
    lo = hi, hi *= 2;
    if (hi > 1e4) throw std::domain_error("no damping gives a restitution this small");
  }
  for (int k = 0; k < 60 && hi - lo > 1e-10 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (dimensionless_collision(family, mid, clamp, opening_share).restitution > e ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace chute
