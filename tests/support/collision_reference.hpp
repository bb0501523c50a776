#pragma once
// Independent reference for a binary head-on collision: the 1D contact ODE of the overlap
//   xi'' = -F_N / M_eff,  F_N = k xi^{3/2} + gamma M_eff xi'  (clamped: max(F_N, 0))
// integrated with classical RK4 at a step far below the simulator's, the separation time found
// by linear interpolation of the last step. Shares no code with the simulator's integrators.

#include <cmath>

namespace chute::testing {

struct CollisionOutcome {
  double contact_time = 0;
  double restitution = 0;  // -xi'(end) / xi'(0)
  bool separated = false;
};

inline CollisionOutcome reference_collision(double k, double gamma, double m_eff, double speed,
                                            bool clamp, double max_time, int steps_per_second) {
  auto accel = [&](double xi, double rate) {
    const double pos = xi > 0 ? xi : 0.0;
    double f = k * pos * std::sqrt(pos) + gamma * m_eff * rate;
    if (clamp && f < 0) f = 0;
    return -f / m_eff;
  };
  const double h = 1.0 / steps_per_second;
  double xi = 0, rate = speed, t = 0;
  while (t < max_time) {
    const double k1x = rate, k1v = accel(xi, rate);
    const double k2x = rate + 0.5 * h * k1v, k2v = accel(xi + 0.5 * h * k1x, rate + 0.5 * h * k1v);
    const double k3x = rate + 0.5 * h * k2v, k3v = accel(xi + 0.5 * h * k2x, rate + 0.5 * h * k2v);
    const double k4x = rate + h * k3v, k4v = accel(xi + h * k3x, rate + h * k3v);
    const double xi_next = xi + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double rate_next = rate + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (xi_next <= 0 && t > 0) {
      const double frac = xi / (xi - xi_next);
      return {t + frac * h, -(rate + frac * (rate_next - rate)) / speed, true};
    }
    xi = xi_next, rate = rate_next, t += h;
  }
  return {t, 0.0, false};
}

// Closed form for the undamped Hertz contact (Landau & Lifshitz).
inline double hertz_contact_time(double k, double m_eff, double speed) {
  return 3.218 * std::pow(m_eff / k, 0.4) * std::pow(speed, -0.2);
}

}  // namespace chute::testing
