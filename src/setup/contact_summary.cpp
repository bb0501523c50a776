#include "setup/contact_summary.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

#include "core/contact_laws.hpp"
#include "core/normal_collision.hpp"

namespace chute {

namespace {

std::string printf_string(const char* pattern, auto... values) {
  char buf[512];
  std::snprintf(buf, sizeof buf, pattern, values...);
  return buf;
}

// "e = 0.9, t_c = 1e-4 s", or "e = 0 (never separates)".
std::string outcome_text(const CollisionOutcome& o) {
  if (!o.separates) return "e = 0 (never separates)";
  return printf_string("e = %.4g, t_c = %.4g s", o.restitution, o.contact_time);
}

}  // namespace

std::string format_contact_law(const Scene& s) {
  const Scene::Contact& c = s.contact;
  const NormalFamily family = normal_family_of(s);
  const double damping = normal_damping_of(s);
  const bool clamp = s.effects.clamp_normal_force;
  std::string out;
  switch (family) {
    case NormalFamily::hertz:
      out += printf_string("normal law                 hertz (eq. 4): k_N = %.6g N/m^1.5, gamma_N = %.6g 1/s", c.k_N,
                           damping);
      break;
    case NormalFamily::linear:
      out += printf_string("normal law                 linear: k_N = %.6g N/m, gamma_N = %.6g 1/s", c.k_N, damping);
      break;
    case NormalFamily::hertz_tsuji:
      out += printf_string("normal law                 hertz_tsuji: k_N = %.6g N/m^1.5, alpha = %.6g", c.k_N, damping);
      break;
  }
  out += clamp ? ", clamped (F_N >= 0)" : ", not clamped";
  out += s.effects.damping_phase == DampingPhase::closing ? ", damped only while closing\n" : "\n";
  if (given(c.restitution))
    out += printf_string("  from                     restitution %.6g%s%s\n", c.restitution,
                         given(c.contact_time) ? printf_string(", contact_time %.6g s", c.contact_time).c_str() : "",
                         given(c.impact_speed) ? printf_string(" at %.6g m/s", c.impact_speed).c_str() : "");
  // The pairs a chute has: two flow discs, and a flow disc on the bed (eq. 7 with bed.effective_mass).
  const double M = s.particles.mass;
  struct Pair {
    const char* name;
    double m_eff;
  };
  std::vector<Pair> pairs = {{"flow pair", 0.5 * M}};
  if (s.bed.type != BedType::none) {
    const bool infinite = s.bed.effective_mass == BedEffectiveMass::infinite_mass;
    pairs.push_back({"on the bed", infinite ? M : effective_mass(M, bed_disc_mass_of(s))});
  }
  // The linear law's collision is the same at every speed: one suffices.
  std::vector<double> speeds = {1.0};
  if (family != NormalFamily::linear) {
    speeds = {0.1, 1.0, 10.0};
    if (given(c.impact_speed) && c.impact_speed != 0.1 && c.impact_speed != 1.0 && c.impact_speed != 10.0)
      speeds.insert(speeds.begin(), c.impact_speed);
  }
  bool stuck = false;
  for (const Pair& p : pairs) {
    std::string line = printf_string("  head-on, %-10s       M_eff = %.4g kg:", p.name, p.m_eff);
    for (std::size_t k = 0; k < speeds.size(); ++k) {
      const CollisionOutcome o = collision(family, c.k_N, damping, clamp, p.m_eff, speeds[k], opening_share_of(s));
      stuck |= !o.separates;
      line += (k ? "; " : " ") +
              (family == NormalFamily::linear ? std::string("at any speed ") : printf_string("at %g m/s ", speeds[k])) +
              outcome_text(o);
    }
    out += line + "\n";
  }
  if (stuck) out += "  (a pair that never separates is held by the attraction of the unclamped damping)\n";
  switch (s.effects.friction) {
    case FrictionLaw::none:
      out += "tangential law             none (no rotation)\n";
      break;
    case FrictionLaw::haff_werner:
      out += printf_string("tangential law             haff_werner (eq. 5): gamma_S = %.6g 1/s, mu = %.6g, no history\n",
                           c.gamma_S, c.mu);
      break;
    case FrictionLaw::cundall_strack:
      out += printf_string("tangential law             cundall_strack: k_T = %.6g N/m, gamma_T = %.6g 1/s, mu = %.6g",
                           c.k_T, c.gamma_T, c.mu);
      out += family == NormalFamily::linear ? printf_string(" (k_T / k_N = %.3g)\n", c.k_T / c.k_N) : "\n";
      break;
  }
  switch (s.effects.rolling) {
    case RollingLaw::none:
      break;
    case RollingLaw::constant_torque:
      out += printf_string("rolling resistance         constant torque mu_R R_eff |F_N|, mu_R = %.6g\n", c.mu_R);
      break;
    case RollingLaw::viscous:
      out += printf_string("rolling resistance         viscous eta_R |w_i - w_j|, eta_R = %.6g N m s\n", c.eta_R);
      break;
  }
  return out;
}

}  // namespace chute
