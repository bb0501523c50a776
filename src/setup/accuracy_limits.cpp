#include "setup/accuracy_limits.hpp"

#include "core/contact_laws.hpp"

#include <cmath>
#include <cstdio>
#include <iterator>

namespace chute {

namespace {

// Largest stable dt on the paper's smooth-bed scene (400 discs, R = 10 m, paper constants;
// stability.csv of scripts/experiments/work-precision.sh: unstable where the energy residual
// passes the guard's 10 % of the energy in play). For the explicit methods the limit is
// set by the damping, so it is kept as gamma_N dt; for the split method by the Hertz spring, so it
// is kept as dt over the Hertz time of the first impact (0.2334 s on that scene).
struct StabilityLimit {
  IntegratorKind integrator;
  bool clamp;
  double gamma_dt;        // explicit methods
  double dt_over_impact;  // split method
};
// Velocity Verlet with integration.contact_onset resolved: its forces read a predicted velocity,
// explicit in the damping, which halves the stable gamma dt (docs/model.md#contact-onset; the
// work-precision report's bisection, velocity-verlet+resolved: stable at 3.7e-4 s, not at 3.8e-4 s).
// Not measured clamped: the unclamped value. Gear's limits do not move with the onset (5.95e-5 s
// stable, 6.08e-5 s not, either way).
constexpr double kResolvedVerletGammaDt = 0.37;
constexpr StabilityLimit kLimits[] = {
    {IntegratorKind::gear_3_16, false, 0.0595, 0},
    {IntegratorKind::gear_3_16, true, 0.0798, 0},
    {IntegratorKind::gear_3_20, false, 0.0595, 0},
    {IntegratorKind::gear_3_20, true, 0.0595, 0},  // not measured clamped: the unclamped value
    {IntegratorKind::velocity_verlet, false, 0.723, 0},
    {IntegratorKind::velocity_verlet, true, 0.692, 0},
    {IntegratorKind::verlet_exact_damping, false, 0, 0.0818 / 0.2334},
    {IntegratorKind::verlet_exact_damping, true, 0, 0.0818 / 0.2334},
};

// Worst relative restitution error of a binary collision (gamma_N = 2/s, 0.3-10 m/s) against the
// steps that resolve the fastest contact (t_c = 0.2514 s at 10 m/s) — results.csv.
struct ErrorPoint {
  double steps, error;
};
constexpr ErrorPoint kGearErrors[] = {{126, 2.4e-3},  {251, 7.11e-4}, {503, 7.34e-4},
                                      {1257, 2.13e-4}, {2514, 1.29e-4}, {5028, 6.84e-5}};
constexpr ErrorPoint kVerletErrors[] = {{126, 3.25e-3},  {251, 7.73e-4}, {503, 8.27e-4},
                                        {1257, 3.30e-4}, {2514, 7.87e-5}, {5028, 3.92e-5}};
constexpr ErrorPoint kSplitErrors[] = {{126, 2.4e-3},  {251, 7.09e-4}, {503, 7.34e-4},
                                       {1257, 2.13e-4}, {2514, 1.29e-4}, {5028, 6.84e-5}};

template <std::size_t N>
double interpolate(const ErrorPoint (&table)[N], double steps) {
  if (steps <= table[0].steps) return table[0].error * table[0].steps / steps;  // first order beyond
  if (steps >= table[N - 1].steps) return table[N - 1].error * table[N - 1].steps / steps;
  for (std::size_t k = 1; k < N; ++k)
    if (steps <= table[k].steps) {
      const double f = std::log(steps / table[k - 1].steps) / std::log(table[k].steps / table[k - 1].steps);
      return std::exp(std::log(table[k - 1].error) + f * (std::log(table[k].error) - std::log(table[k - 1].error)));
    }
  return table[N - 1].error;
}

std::string format(const char* pattern, double a, double b, double c = 0) {
  char buf[512];
  std::snprintf(buf, sizeof buf, pattern, a, b, c);
  return buf;
}

}  // namespace

double expected_restitution_error(IntegratorKind integrator, double steps_per_collision) {
  switch (integrator) {
    case IntegratorKind::gear_3_16:
    case IntegratorKind::gear_3_20:
      return interpolate(kGearErrors, steps_per_collision);
    case IntegratorKind::velocity_verlet:
      return interpolate(kVerletErrors, steps_per_collision);
    case IntegratorKind::verlet_exact_damping:
      break;
  }
  return interpolate(kSplitErrors, steps_per_collision);
}

std::vector<std::string> integration_warnings(const Scene& s, double first_impact_hertz_time,
                                              double fast_hertz_time, double tolerance) {
  std::vector<std::string> out;
  const double dt = s.integration.dt;
  for (const StabilityLimit& limit : kLimits) {
    if (limit.integrator != s.integration.integrator || limit.clamp != s.effects.clamp_normal_force) continue;
    const bool predicted = s.integration.contact_onset == ContactOnset::resolved &&
                           s.integration.integrator == IntegratorKind::velocity_verlet;
    const double gamma_dt_limit = predicted ? kResolvedVerletGammaDt : limit.gamma_dt;
    // Measured for a damping gamma_N M_eff dxi/dt (hertz; the linear law damps alike).
    const bool rate_damping = normal_family_of(s) != NormalFamily::hertz_tsuji;
    if (gamma_dt_limit > 0 && s.effects.normal_damping && rate_damping && s.contact.gamma_N * dt > gamma_dt_limit)
      out.push_back(format(predicted ? "warning: gamma_N dt = %.3g is beyond the measured stability limit %.3g of "
                                       "velocity-verlet with integration.contact_onset resolved (largest stable dt "
                                       "%.3g s here); see docs/reports/accuracy.md"
                                     : "warning: gamma_N dt = %.3g is beyond the measured stability limit %.3g of this "
                                       "integrator (largest stable dt %.3g s here); see docs/reports/accuracy.md",
                           s.contact.gamma_N * dt, gamma_dt_limit, gamma_dt_limit / s.contact.gamma_N));
    if (limit.dt_over_impact > 0 && first_impact_hertz_time > 0 &&
        dt / first_impact_hertz_time > limit.dt_over_impact)
      out.push_back(format("warning: dt = %.3g s is %.3g of the first impact's Hertz time, beyond the measured "
                           "stability limit %.3g of this integrator; see docs/reports/accuracy.md",
                           dt, dt / first_impact_hertz_time, limit.dt_over_impact));
  }
  const double error = expected_restitution_error(s.integration.integrator, fast_hertz_time / dt);
  if (error > tolerance)
    out.push_back(format("warning: expected restitution error %.2g%% at %.0f steps per 10 m/s collision "
                         "exceeds the tolerance %.2g%% (check --tolerance); lower integration.dt",
                         100 * error, fast_hertz_time / dt, 100 * tolerance));
  return out;
}

}  // namespace chute
