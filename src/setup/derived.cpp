#include "setup/derived.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <cstdio>

#include "core/contact_laws.hpp"
#include "core/radius_maths.hpp"
#include "setup/accuracy_limits.hpp"
#include "setup/bed.hpp"
#include "setup/budget.hpp"
#include "setup/initial_state.hpp"
#include "setup/pile.hpp"

namespace chute {
namespace {
// The damping ratio zeta = rate / (2 omega_0) of a contact resting under one disc's weight. Tsuji's
// damping grows as xi^(1/4) while the Hertz spring's frequency grows as xi^(1/4) too, so its ratio
// is alpha / (2 sqrt(3/2)) at every overlap (Tsuji, Tanaka & Ishida 1992); a Hertz contact
// without weight on it (no gravity: zero resting overlap) has no frequency, and any damping
// overdamps it.
double resting_damping_ratio(NormalFamily family, double alpha, double rate, double omega0) {
  if (family == NormalFamily::hertz_tsuji) return alpha / (2 * std::sqrt(1.5));
  if (omega0 > 0) return rate / (2 * omega0);
  return rate > 0 ? std::numeric_limits<double>::infinity() : 0.0;
}

std::string damping_regime(double ratio, const Scene& s) {
  const bool tsuji = s.contact.normal_law == TsujiHertzNormal::scene_name;
  const std::string at_every = tsuji ? "; hertz_tsuji: the same at every overlap" : "";
  if (ratio == 0) return "no normal damping: elastic contacts";
  return std::string(ratio > 1 ? "contacts are overdamped" : "contacts are underdamped") + at_every;
}

}  // namespace

double hertz_collision_time(double m_eff, double k_N, double speed) {
  return 3.218 * std::pow(m_eff / k_N, 0.4) * std::pow(speed, -0.2);
}

DerivedQuantities derive_quantities(const Scene& s) {
  DerivedQuantities q;
  // Counted, not built: a lattice start costs no memory per disc here, whatever its size.
  const BedSize bed = measure_bed(s);
  const StartSummary start = start_summary(s, bed.length);
  const double R = s.particles.radius, M = s.particles.mass;
  const double g_normal = normal_gravity(s);
  q.flow_discs = start.discs;
  q.bed_discs = bed.discs;
  q.radius_min = start.radius_min, q.radius_max = start.radius_max;
  q.mass_min = start.mass_min, q.mass_max = start.mass_max;
  q.chute_length = bed.length;
  // Rows of discs of radius R of the same total area (a disc's area over pi R^2 is its mass
  // over M): N rows deep for discs of one size.
  q.column_rows = static_cast<double>(q.flow_discs) * mean_mass_ratio(s) * 2.0 * R / bed.length;
  q.radii_drawn = start.drawn;
  q.radius_sample = start.sample;
  q.weight_overlap_ratio = weight_overlap_ratio(static_cast<double>(q.flow_discs), bed.length, s);
  const double drop = std::max(0.0, (s.initial.first_row_height_R - 1.0 - s.bed.radius_ratio) * R);
  q.first_impact_speed = std::sqrt(2.0 * g_normal * drop);
  const double m_eff = M / 2;
  const NormalFamily family = normal_family_of(s);
  // The elastic law's collision time: Hertz's depends on the impact speed, the linear spring's not.
  auto elastic_time = [&](double speed) {
    return family == NormalFamily::linear ? M_PI * std::sqrt(m_eff / s.contact.k_N)
                                          : hertz_collision_time(m_eff, s.contact.k_N, speed);
  };
  q.hertz_time_first_impact = q.first_impact_speed > 0 ? elastic_time(q.first_impact_speed) : 0;
  q.hertz_time_1 = elastic_time(1.0);
  q.hertz_time_10 = elastic_time(10.0);
  // The spring linearised at the resting overlap under one disc's weight, and the damping rate
  // there (Tsuji's grows with the overlap as xi^{1/4}).
  const double rest_overlap = elastic_overlap_at(s, M * g_normal);
  const double stiffness =
      family == NormalFamily::linear ? s.contact.k_N : 1.5 * s.contact.k_N * std::sqrt(rest_overlap);
  const double omega0 = std::sqrt(stiffness / m_eff);
  const double alpha = s.effects.normal_damping ? s.contact.alpha : 0.0;
  const double rate = !s.effects.normal_damping           ? 0.0
                      : family == NormalFamily::hertz_tsuji ? alpha * std::sqrt(s.contact.k_N / m_eff) *
                                                                  std::pow(rest_overlap, 0.25)
                                                            : s.contact.gamma_N;
  q.gamma_N_dt = rate * s.integration.dt;
  q.resting_damping_ratio = resting_damping_ratio(family, alpha, rate, omega0);
  q.simulated_time = static_cast<double>(s.integration.steps) * s.integration.dt;
  // The estimate a run is refused by (check_discs_fit), so that check prints what decides.
  const double n = static_cast<double>(q.flow_discs);
  q.memory_bytes = memory_need(s, n, static_cast<double>(q.bed_discs)).total();
  auto frames = [&](long every) {  // steps / every + 1, short of overflow at steps = LONG_MAX, every = 1
    return every > 0 ? std::min(s.integration.steps / every, std::numeric_limits<long>::max() - 1) + 1 : 0L;
  };
  q.energy_frames = frames(s.output.energy_interval);
  q.trajectory_frames = frames(s.output.trajectory_interval);
  q.output_bytes = output_bytes_bound(s, n, static_cast<double>(q.bed_discs), q.radius_min, q.radius_max);
  return q;
}

namespace {
// "10 m" for one value, "4.5 .. 10 m" for a range (a start file of several sizes).
std::string value_or_range(double lo, double hi, const char* unit) {
  char buf[96];
  if (lo == hi)
    std::snprintf(buf, sizeof buf, "%g %s", lo, unit);
  else
    std::snprintf(buf, sizeof buf, "%g .. %g %s", lo, hi, unit);
  return buf;
}
}  // namespace

namespace {
// The distribution asked for, its reference R, and the sample a run would draw (the lattice's
// radii, not placed): what the flow discs line's range summarises.
std::string format_radius_sample(const DerivedQuantities& q, const Scene& s) {
  const RadiusDistribution& d = s.particles.distribution;
  const RadiusSample& r = q.radius_sample;
  char law[256];
  switch (d.law) {
    case RadiusLaw::uniform:
      std::snprintf(law, sizeof law, "uniform in [%g, %g] m", d.min, d.max);
      break;
    case RadiusLaw::normal:
      std::snprintf(law, sizeof law, "normal, mean %g m, std %g m, truncated to [%g, %g] m", d.mean, d.std, d.min,
                    d.max);
      break;
    case RadiusLaw::lognormal:
      std::snprintf(law, sizeof law, "lognormal, median %g m, sigma %g, truncated to [%g, %g] m", d.median, d.sigma,
                    d.min, d.max);
      break;
    case RadiusLaw::bidisperse:
      if (d.fraction_basis == FractionBasis::number)
        std::snprintf(law, sizeof law, "bidisperse %g m and %g m, large_fraction %g by number", d.small, d.large,
                      d.large_fraction);
      else
        std::snprintf(law, sizeof law, "bidisperse %g m and %g m, large_fraction %g by volume (area), %.4g by number",
                      d.small, d.large, d.large_fraction, large_number_fraction(d));
      break;
    case RadiusLaw::single:
      law[0] = 0;
      break;
  }
  // The lattice's area fraction: the discs' area over the rows they fill, L x rows x pitch.
  const double pitch = s.initial.spacing_R * s.particles.radius;
  const double columns = std::floor(q.chute_length / pitch);
  const double lattice_rows = std::ceil(static_cast<double>(q.flow_discs) / columns);
  const double packing = r.area / (q.chute_length * lattice_rows * pitch);
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "radius distribution        %s\n"
                "reference radius R         %g m (the smallest radius the distribution gives; every _R length and "
                "M = %g kg refer to it, a disc weighs M (r/R)^2)\n"
                "drawn radii                min %.6g m, max %.6g m, mean %.6g m, std %.4g m (%ld discs)\n",
                law, s.particles.radius, s.particles.mass, r.min, r.max, r.mean, r.std, q.flow_discs);
  std::string out = buf;
  if (d.law == RadiusLaw::bidisperse) {
    std::snprintf(buf, sizeof buf, "species                    %ld small (%g m), %ld large (%g m); large by area %.4g\n",
                  r.small_count, d.small, r.large_count, d.large,
                  static_cast<double>(r.large_count) * d.large * d.large /
                      (static_cast<double>(r.large_count) * d.large * d.large +
                       static_cast<double>(r.small_count) * d.small * d.small));
    out += buf;
  }
  std::snprintf(buf, sizeof buf, "disc area                  %.6g m^2, an area fraction %.3g of the %.0f lattice rows\n",
                r.area, packing, lattice_rows);
  return out + buf;
}
// Both forms of each output's cadence: the steps every reader of the scene uses, and the seconds
// that stay fixed when integration.dt changes (output.*_every).
std::string format_cadence(const Scene& s) {
  auto one = [&](const char* what, long every) {
    if (every <= 0) return std::string(what) + " off";
    char text[160];
    std::snprintf(text, sizeof text, "%s every %ld steps = %.6g s", what, every,
                  static_cast<double>(every) * s.integration.dt);
    return std::string(text);
  };
  return "output cadence             " + one("energies", s.output.energy_interval) + ", " +
         one("trajectory frames", s.output.trajectory_interval) + "\n";
}
}  // namespace

std::string format_derived(const DerivedQuantities& q, const Scene& s, double tolerance) {
  const double R = s.particles.radius;
  char buf[4096];
  std::snprintf(
      buf, sizeof buf,
      "flow discs                 %ld (R = %s, M = %s)\n"
      "bed discs                  %ld (%s, R_S = %g m)\n"
      "chute length L             %.6g m = %.4f R (requested %g R)\n"
      "close-packed rows          %.1f\n"
      "overlap under own weight   %.3f R at the bottom contact (elastic law, close-packed column)\n"
      "first impact speed         %.3g m/s (lowest lattice row onto the bed)\n"
      "elastic collision time     %.4g s at first impact, %.4g s at 1 m/s, %.4g s at 10 m/s\n"
      "steps per collision        %.0f at 10 m/s (t_c / dt)\n"
      "restitution error          %.2g%% expected at that resolution (%s; docs/reports/accuracy.md)\n"
      "damping rate x dt          %.4g (gamma_N dt; Tsuji: the rate at rest)\n"
      "damping ratio at rest      %.3g (%s)\n"
      "simulated time             %.6g s in %ld steps of %g s\n"
      "memory (estimate)          %.3g MB\n"
      "output size (upper bound)  %.3g MB (%ld trajectory frames, %ld energy samples)\n",
      q.flow_discs, value_or_range(q.radius_min, q.radius_max, "m").c_str(),
      value_or_range(q.mass_min, q.mass_max, "kg").c_str(), q.bed_discs, to_string(s.bed.type).c_str(),
      s.bed.radius_ratio * R, q.chute_length, q.chute_length / R, s.chute.length_R, q.column_rows,
      q.weight_overlap_ratio, q.first_impact_speed, q.hertz_time_first_impact, q.hertz_time_1,
      q.hertz_time_10, q.hertz_time_10 / s.integration.dt,
      100 * expected_restitution_error(s.integration.integrator, q.hertz_time_10 / s.integration.dt),
      to_string(s.integration.integrator).c_str(), q.gamma_N_dt, q.resting_damping_ratio,
      damping_regime(q.resting_damping_ratio, s).c_str(), q.simulated_time,
      s.integration.steps, s.integration.dt, q.memory_bytes / 1e6, q.output_bytes / 1e6,
      q.trajectory_frames, q.energy_frames);
  std::string out = buf + format_cadence(s);
  if (q.radii_drawn) out += format_radius_sample(q, s);
  if (q.weight_overlap_ratio > 0.3)
    out += "warning: overlaps under the flow's weight exceed 0.3 R; raise particles.radius or contact.k_N\n";
  if (q.hertz_time_10 / s.integration.dt < 20)
    out += "warning: fewer than 20 steps per collision at 10 m/s; lower integration.dt\n";
  for (const std::string& w : integration_warnings(s, q.hertz_time_first_impact, q.hertz_time_10, tolerance))
    out += w + "\n";
  return out;
}

}  // namespace chute
