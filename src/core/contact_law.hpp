#pragma once
// The contact force laws as small value types whose capabilities are known at compile time:
// the paper's (Pöschel 1993, eqs. 3-7) and the ones chute-flow studies use since (a linear
// spring-dashpot, Hertz with a restitution-setting damping, a tangential spring with history,
// rolling resistance). A frictionless law has no tangential part at all, so the kernel built
// from it never reads or writes angular velocities (MercuryDPM's "empty" friction); a law
// without history or rolling resistance compiles neither in.
// Each part carries everything the kernels ask of it, as a HOOMD-blue evaluator does: the force,
// the elastic force and its energy (the energy ledger, the split method's conservative pass),
// and the exact impulse of its dissipative term over a time h (the split method's relaxation,
// kernel/split_damping.hpp). Signs as in docs/model.md#contact-law-eqs-37; where the paper's text
// slips, the comment says so. The laws a scene can name are registered in core/contact_laws.hpp.
//
// What is a type and what a number: the law's family (Hertz, linear, Hertz-Tsuji), its
// tangential part and its rolling part change which terms exist and are types; whether the
// normal force is clamped at zero and how strongly it is damped (zero: elastic) are run-time
// members, a select and a multiply per pair (docs/reports/performance.md, "what each effect
// costs"), which keeps the kernels at 3 normal families x 5 tangential parts x 2 integrators
// plus the split method's 6.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>

namespace chute {

// Eq. 7: effective mass of a two-body contact.
[[gnu::always_inline]] inline double effective_mass(double m_i, double m_j) { return m_i * m_j / (m_i + m_j); }

// Eq. 4, elastic part: Hertz's 3/2 law (a 3D exponent used in 2D "to mimic 3D behaviour").
[[gnu::always_inline]] inline double hertz_elastic_force(double k_N, double overlap) {
  return k_N * overlap * std::sqrt(overlap);
}

// Potential of the Hertz force: integral of k xi^{3/2} d xi.
inline double hertz_elastic_energy(double k_N, double overlap) {
  return 0.4 * k_N * overlap * overlap * std::sqrt(overlap);
}

// Eq. 4 with docs/model.md's reading: only the normal component of the relative velocity damps,
// xi_dot = -(v_i - v_j).n is the overlap's growth rate. Positive = repulsive.
[[gnu::always_inline]] inline double damped_hertz_normal_force(double k_N, double gamma_N, double m_eff, double overlap,
                                                               double overlap_rate) {
  return hertz_elastic_force(k_N, overlap) + gamma_N * m_eff * overlap_rate;
}

// The linear spring-dashpot (Cundall & Strack 1979): F_N = k_N xi + gamma_N M_eff dxi/dt, the
// damping written as the paper writes its own (a rate times M_eff), so that e and t_c follow in
// closed form from k_N / M_eff and gamma_N (core/normal_collision.hpp).
[[gnu::always_inline]] inline double linear_normal_force(double k_N, double gamma_N, double m_eff, double overlap,
                                                         double overlap_rate) {
  return k_N * overlap + gamma_N * m_eff * overlap_rate;
}

// Hertz with Tsuji's damping (Tsuji, Tanaka & Ishida 1992): F_N = k_N xi^{3/2} + alpha
// sqrt(M_eff k_N) xi^{1/4} dxi/dt. The damping scales with the spring's stiffness k_N
// xi^{1/2}, so the restitution coefficient depends on alpha alone: neither on the impact speed
// nor on the pair's masses. alpha is solved from the requested e (core/normal_collision.hpp).
[[gnu::always_inline]] inline double tsuji_hertz_normal_force(double k_N, double alpha, double m_eff, double overlap,
                                                              double overlap_rate) {
  const double root = std::sqrt(overlap);
  return k_N * overlap * root + alpha * std::sqrt(m_eff * k_N) * std::sqrt(root) * overlap_rate;
}

// F_N >= 0 when asked (least_force 0; -inf: not clamped): no attraction from the damping while
// discs separate, as most DEM codes do. A number, not a flag: with a bool in the law the pair
// loop does not vectorise (GCC 12), with a number it does, and max(F, -inf) is F to the bit.
[[gnu::always_inline]] inline double no_less_than(double least_force, double force) {
  return force < least_force ? least_force : force;
}
inline constexpr double kNoClamp = -std::numeric_limits<double>::infinity();

// The overlap rate eq. 4's damping acts on. As written it acts on every rate; read as acting
// only while the contact closes (effects.normal_damping_while: closing), the opening rates are
// scaled by opening_share = 0. A multiply, not a branch: 1 x rate is rate to the bit.
[[gnu::always_inline]] inline double damped_overlap_rate(double opening_share, double overlap_rate) {
  return overlap_rate < 0 ? opening_share * overlap_rate : overlap_rate;
}

// The share of the window [t - h, t + h] around a force evaluation that a pair spends in
// contact, its overlap taken as linear in time at the rate the force sees: xi(t) = overlap,
// signed (< 0 apart). A linear damping's impulse over the window is gamma M_eff times the change
// of max(xi, 0) across it, exactly, which is the damping force at the evaluation times this share
// times 2h. Sampling the force instead (share 1 while touching, 0 apart) errs by up to
// gamma M_eff |dxi/dt| h at the touch and at the release, depending on where in the step they
// fall: a restitution error of first order in dt (docs/model.md#contact-onset). h = dt/2: the
// window of a force sample in velocity Verlet's kicks.
[[gnu::always_inline]] inline double onset_damping_share(double signed_overlap, double overlap_rate, double h) {
  const double spread = h * std::abs(overlap_rate);
  const double lo = signed_overlap - spread, hi = signed_overlap + spread;
  const double in_contact = (hi > 0 ? hi : 0.0) - (lo > 0 ? lo : 0.0);
  const double width = hi - lo;
  // Divides unconditionally (by 1 when the window is empty), so that the pair loop vectorises.
  const double share = in_contact / (width > 0 ? width : 1.0);
  return width > 0 ? share : (signed_overlap > 0 ? 1.0 : 0.0);
}

// A damping term -c u on a normal relative velocity u, alone over a time h and solved exactly
// (the split method, kernel/split_damping.hpp): u(h) = u0 exp(-c inv_mu h) for a pair of
// reduced inverse mass inv_mu, c the law's damping_rate; damping_impulse_with gives the impulse
// along n that does this. Clamped, the total normal impulse over h stays >= 0: the damping takes
// back at most the spring's `spring_impulse`. u > 0 opens the contact; the decay never changes
// u's sign, so damping that acts on opening rates with a share (damped_overlap_rate) is solved
// exactly by the same exponential at c times that share. The two factors depend on the pair's
// type and overlap only, not on u0, so the split method computes them once per step.
struct DampingDecay {
  double closing = 1, opening = 1;
};
inline DampingDecay damping_decay(double rate, double inv_mu, double h, double opening_share) {
  return {std::exp(-rate * inv_mu * h), std::exp(-(opening_share * rate) * inv_mu * h)};
}
inline double damping_impulse_with(const DampingDecay& decay, double u0, double inv_mu, double spring_impulse,
                                   bool clamp) {
  const double u1 = u0 * (u0 > 0 ? decay.opening : decay.closing);
  const double p = (u1 - u0) / inv_mu;
  return clamp ? std::max(p, -spring_impulse) : p;
}

// The paper's normal law (contact.normal_law: hertz): eq. 4, elastic when gamma_N = 0 (scene:
// effects.normal_damping false), clamped with effects.clamp_normal_force.
struct HertzNormal {
  double k_N = 0;
  double gamma_N = 0;  // 1/s, times M_eff
  bool clamp = false;
  double least_force = clamp ? 0.0 : kNoClamp;
  double opening_share = 1.0;  // damped_overlap_rate
  static constexpr std::string_view scene_name = "hertz";
  bool damps() const { return gamma_N != 0; }
  std::string name() const { return gamma_N == 0 ? "hertz-elastic" : clamp ? "hertz-damped-clamped" : "hertz-damped"; }
  [[gnu::always_inline]] double elastic_force(double overlap) const { return hertz_elastic_force(k_N, overlap); }
  double elastic_energy(double overlap) const { return hertz_elastic_energy(k_N, overlap); }
  [[gnu::always_inline]] double force(double m_eff, double overlap, double overlap_rate) const {
    const double rate = damped_overlap_rate(opening_share, overlap_rate);
    return no_less_than(least_force, damped_hertz_normal_force(k_N, gamma_N, m_eff, overlap, rate));
  }
  double damping_rate(double m_eff, double) const { return gamma_N * m_eff; }  // the coefficient of dxi/dt
};

// contact.normal_law: linear.
struct LinearNormal {
  double k_N = 0;      // N/m
  double gamma_N = 0;  // 1/s, times M_eff
  bool clamp = false;
  double least_force = clamp ? 0.0 : kNoClamp;
  double opening_share = 1.0;  // damped_overlap_rate
  static constexpr std::string_view scene_name = "linear";
  bool damps() const { return gamma_N != 0; }
  std::string name() const {
    return gamma_N == 0 ? "linear-elastic" : clamp ? "linear-damped-clamped" : "linear-damped";
  }
  [[gnu::always_inline]] double elastic_force(double overlap) const { return k_N * overlap; }
  double elastic_energy(double overlap) const { return 0.5 * k_N * overlap * overlap; }
  [[gnu::always_inline]] double force(double m_eff, double overlap, double overlap_rate) const {
    const double rate = damped_overlap_rate(opening_share, overlap_rate);
    return no_less_than(least_force, linear_normal_force(k_N, gamma_N, m_eff, overlap, rate));
  }
  double damping_rate(double m_eff, double) const { return gamma_N * m_eff; }  // the coefficient of dxi/dt
};

// contact.normal_law: hertz_tsuji.
struct TsujiHertzNormal {
  double k_N = 0;    // N/m^1.5
  double alpha = 0;  // dimensionless, from contact.restitution
  bool clamp = false;
  double least_force = clamp ? 0.0 : kNoClamp;
  double opening_share = 1.0;  // damped_overlap_rate
  static constexpr std::string_view scene_name = "hertz_tsuji";
  bool damps() const { return alpha != 0; }
  std::string name() const {
    return alpha == 0 ? "hertz-elastic" : clamp ? "hertz-tsuji-clamped" : "hertz-tsuji";
  }
  [[gnu::always_inline]] double elastic_force(double overlap) const { return hertz_elastic_force(k_N, overlap); }
  double elastic_energy(double overlap) const { return hertz_elastic_energy(k_N, overlap); }
  [[gnu::always_inline]] double force(double m_eff, double overlap, double overlap_rate) const {
    const double rate = damped_overlap_rate(opening_share, overlap_rate);
    return no_less_than(least_force, tsuji_hertz_normal_force(k_N, alpha, m_eff, overlap, rate));
  }
  // At the overlap the conservative pass left (the split method holds positions during it).
  double damping_rate(double m_eff, double overlap) const {
    return alpha * std::sqrt(m_eff * k_N) * std::sqrt(std::sqrt(overlap));
  }
};

// Eq. 5 with the sign made explicit: the force opposes the slip v_t and is capped by Coulomb's
// mu |F_N| (|F_N| as the paper writes it, so the cap also holds while the damping attracts).
[[gnu::always_inline]] inline double haff_werner_tangential_force(double gamma_S, double mu, double m_eff, double slip,
                                                                  double normal_force) {
  const double viscous = gamma_S * m_eff * std::abs(slip);
  const double coulomb = mu * std::abs(normal_force);
  const double magnitude = viscous < coulomb ? viscous : coulomb;
  // Against the slip; zero slip gives zero magnitude. copysign, not a branch on the sign,
  // which is random from contact to contact and so mispredicted half the time.
  return std::copysign(magnitude, -slip);
}

// A tangential spring-dashpot with Coulomb truncation (Cundall & Strack 1979): the spring's
// stretch s is the slip integrated over the contact's life, s' = s + v_t dt; the force
// -k_T s' - gamma_T M_eff v_t is truncated at mu |F_N|, and then the spring is set back to the
// stretch at which spring and dashpot together give exactly that force (LAMMPS's
// linear_history does the same), so a sliding contact holds mu |F_N| and, when the slip reverses,
// starts from it. In 2D the tangent plane is a line: the stretch is a signed length along t, so
// carrying it with the contact as the contact turns is exact.
//
// What the contact loses: the dashpot's gamma_T M_eff v_t^2, and at a truncation the energy the
// spring gives up, (k_T/2)(s_trial^2 - s'^2), per step (inv_dt: 1/dt). The spring's own work is not
// a loss: its energy is stored (Engine::energy reports it as elastic), and the velocity Verlet
// step exchanges it with the discs' kinetic energy to second order, with no drift.
struct TangentialSpring {
  double force;      // along t
  double stretch;    // after this step
  double loss_rate;  // energy lost per unit time, >= 0
};
[[gnu::always_inline]] inline TangentialSpring cundall_strack_force(double k_T, double gamma_T, double mu, double dt,
                                                                    double inv_dt, double m_eff, double slip,
                                                                    double normal_force, double stretch) {
  const double trial_stretch = stretch + slip * dt;
  const double dashpot = gamma_T * m_eff * slip;
  const double trial = -k_T * trial_stretch - dashpot;
  const double cap = mu * std::abs(normal_force);
  const bool slides = std::abs(trial) > cap;
  const double force = slides ? std::copysign(cap, trial) : trial;
  const double kept = slides ? -(force + dashpot) / k_T : trial_stretch;
  const double released = 0.5 * k_T * (trial_stretch * trial_stretch - kept * kept);
  return {force, kept, dashpot * slip + (slides ? released * inv_dt : 0.0)};
}

struct NoFriction {
  static constexpr bool has_tangential = false;
  static constexpr bool has_history = false;
  static constexpr bool active() { return false; }
  static const char* name() { return "frictionless"; }
};

struct HaffWernerFriction {
  double gamma_S = 0;
  double mu = 0;
  static constexpr bool has_tangential = true;
  static constexpr bool has_history = false;
  static constexpr bool active() { return true; }
  static const char* name() { return "haff-werner"; }
  [[gnu::always_inline]] double force(double m_eff, double slip, double normal_force) const {
    return haff_werner_tangential_force(gamma_S, mu, m_eff, slip, normal_force);
  }
  // The viscous term alone over a time h, solved exactly as damping_impulse_with does for the
  // normal part: the slip w of inverse mass inv_k (rotation included) decays by slip_decay, a
  // factor of the pair and not of w0 (the split method keeps it for the step); the impulse is
  // capped by Coulomb's mu |normal impulse over h|.
  double slip_decay(double m_eff, double inv_k, double h) const { return std::exp(-gamma_S * m_eff * inv_k * h); }
  double slip_impulse_with(double decay, double w0, double inv_k, double normal_impulse) const {
    const double q = (w0 * decay - w0) / inv_k;
    const double cap = mu * std::abs(normal_impulse);
    return std::clamp(q, -cap, cap);
  }
};

// effects.friction: cundall_strack. dt is the step the stretch advances by per force
// evaluation (every integrator here evaluates the forces once per step); 0 holds it (the
// evaluation an integrator's start makes, which is not a step), with inv_dt = 0.
struct CundallStrackFriction {
  double k_T = 0;      // N/m
  double gamma_T = 0;  // 1/s, times M_eff
  double mu = 0;
  double dt = 0;
  double inv_dt = 0;
  static constexpr bool has_tangential = true;
  static constexpr bool has_history = true;
  static constexpr bool active() { return true; }
  static const char* name() { return "cundall-strack"; }
  [[gnu::always_inline]] TangentialSpring force(double m_eff, double slip, double normal_force, double stretch) const {
    return cundall_strack_force(k_T, gamma_T, mu, dt, inv_dt, m_eff, slip, normal_force, stretch);
  }
  double spring_energy(double stretch) const { return 0.5 * k_T * stretch * stretch; }
};

// Rolling resistance: a torque against the relative rolling rate w_r = w_i - w_j of magnitude
// mu_R R_eff |F_N| (the constant directional torque, LIGGGHTS's "cdt", MercuryDPM's rolling
// friction without its spring) plus eta_R |w_r| (viscous), R_eff = r_i r_j / (r_i + r_j). Two
// discs spinning the same way slide, they do not roll: w_r = 0 and no torque. The torque never
// reverses w_r within one step: it is capped at I_eff |w_r| / dt (1/I_eff = 1/I_i + 1/I_j), the
// torque that stops the relative rolling in exactly one step, so that a disc that has stopped
// rolling stays stopped instead of rocking +- mu_R R_eff |F_N| from step to step. A couple
// (torque_j = -torque_i): no force, so momentum and angular momentum are untouched.
[[gnu::always_inline]] inline double rolling_resistance_torque(double mu_R, double eta_R, double inv_dt, double spin,
                                                               double normal_force, double rolling_radius,
                                                               double rolling_inertia) {
  const double resisting = mu_R * rolling_radius * std::abs(normal_force) + eta_R * std::abs(spin);
  const double stopping = rolling_inertia * std::abs(spin) * inv_dt;
  const double magnitude = resisting < stopping ? resisting : stopping;
  return std::copysign(magnitude, -spin);
}

struct NoRolling {
  static constexpr bool active = false;
};

// effects.rolling_resistance: constant_torque (eta_R = 0) or viscous (mu_R = 0).
struct RollingResistance {
  double mu_R = 0;    // dimensionless
  double eta_R = 0;   // N m s
  double inv_dt = 0;  // 1/dt for the no-reversal cap; 0 holds the torque off (an integrator's start)
  static constexpr bool active = true;
  static const char* name() { return "rolling"; }
  [[gnu::always_inline]] double torque(double spin, double normal_force, double rolling_radius,
                                       double rolling_inertia) const {
    return rolling_resistance_torque(mu_R, eta_R, inv_dt, spin, normal_force, rolling_radius, rolling_inertia);
  }
};

// Relative state of one contact, i against j (j may be a fixed bed disc or the wall).
struct ContactKinematics {
  double nx, ny;          // unit normal from j to i
  double overlap;         // xi = r_i + r_j - |x_i - x_j| > 0
  double dvx, dvy;        // v_i - v_j
  double omega_i, omega_j;
  double lever_i, lever_j;  // centre-to-contact distances
  double m_eff;
  double stretch = 0;          // the tangential spring's stretch before this step (laws with history)
  double rolling_radius = 0;   // R_eff (laws with rolling resistance)
  double rolling_inertia = 0;  // I_eff (laws with rolling resistance)
  // integration.contact_onset resolved (onset_damping_share): the share of the step around the
  // force evaluation the pair spends in contact, which the normal damping is scaled by; and 1
  // when the pair touches at the evaluation, 0 when it touches only within the step (then it
  // has no tangential force). Both 1 as sampled: x 1 is x to the bit.
  double damping_share = 1;
  double touching_share = 1;
};

struct ContactResponse {
  double fx = 0, fy = 0;           // force on i (j gets the opposite)
  double torque_i = 0, torque_j = 0;
  double power_normal = 0;         // rate of energy loss to normal damping, >= 0 in exact arithmetic
  double power_tangential = 0;     // rate of energy loss to friction and rolling resistance, >= 0
  double stretch = 0;              // the tangential spring's stretch after this step (laws with history)
};

// Lever arms: the contact point is taken at the centre of the overlap lens, r_i - xi/2 from i's
// centre. The paper uses R; with R the tangential forces' torques would not balance the orbital
// torque of the pair (lever sum 2R != |x_i - x_j|), so a free pair would not conserve angular
// momentum. With r - xi/2 the two arms add up to the centre distance exactly.
[[gnu::always_inline]] inline double contact_lever(double radius, double overlap) { return radius - 0.5 * overlap; }
// The lever the law uses (effects.lever_arm): contact_lever at overlap_share 0.5, the radius as
// eq. 6 writes it at 0.
[[gnu::always_inline]] inline double lever_arm(double radius, double overlap, double overlap_share) {
  return radius - overlap_share * overlap;
}

// How the tangential part reads eqs. 5-6 where the text leaves a choice
// (docs/model.md#open-choices); the defaults are the physical reading. Numbers, not flags, so
// the pair loop still vectorises; at the defaults every term is the same to the bit.
struct TangentialReading {
  double partner_spin_sign = 1.0;  // -1: eq. 6's rotation term l (w_i - w_j) as printed
  double cap_on_elastic = 0.0;     // > 0: Coulomb's cap mu |F_N| on the elastic normal force only
};

template <class Normal, class Friction, class Rolling = NoRolling>
struct ContactLaw {
  Normal normal;
  Friction friction;
  Rolling rolling{};
  TangentialReading reading{};
  static constexpr bool uses_rotation = Friction::has_tangential;
  static constexpr bool has_history = Friction::has_history;
  static constexpr bool has_rolling = Rolling::active;
  static_assert(!has_rolling || uses_rotation, "rolling resistance needs rotating discs");

  std::string name() const {
    std::string n = normal.name() + "+" + Friction::name();
    if constexpr (has_rolling) n += std::string("+") + Rolling::name();
    return n;
  }

  // Eqs. 3-6. t = (-n_y, n_x); the slip at the contact point is
  //   v_t = (v_i - v_j).t - (l_i w_i + l_j w_j)
  // (the paper's eq. 6 writes R (w_i - w_j): a sign slip, since surface velocities of two discs
  // spinning the same way oppose each other at their contact; reading.partner_spin_sign -1
  // runs it as printed).
  // Always inlined: the pair loop vectorises only with the law inside it.
  [[gnu::always_inline]] ContactResponse respond(const ContactKinematics& c) const {
    ContactResponse out;
    const double overlap_rate = -(c.dvx * c.nx + c.dvy * c.ny);
    const double fn = normal.force(c.m_eff, c.overlap, overlap_rate * c.damping_share);
    // Exact for clamped and unclamped: loss = (F_N - elastic force) xi_dot.
    out.power_normal = (fn - normal.elastic_force(c.overlap)) * overlap_rate;
    out.fx = fn * c.nx;
    out.fy = fn * c.ny;
    if constexpr (Friction::has_tangential) {
      const double tx = -c.ny, ty = c.nx;
      const double along_t = c.dvx * tx + c.dvy * ty;
      const double slip = along_t - (c.lever_i * c.omega_i + c.lever_j * c.omega_j);
      // The slip the force opposes; as printed, it is not the contact point's, so the force can
      // do positive work: the energy ledger takes the work on the real slip either way.
      const double read_slip =
          along_t - (c.lever_i * c.omega_i + reading.partner_spin_sign * (c.lever_j * c.omega_j));
      const double cap_force = reading.cap_on_elastic > 0 ? normal.elastic_force(c.overlap) : fn;
      double fs;
      if constexpr (Friction::has_history) {
        const TangentialSpring spring = friction.force(c.m_eff, read_slip, cap_force, c.stretch);
        fs = spring.force;
        out.stretch = spring.stretch;
        out.power_tangential = spring.loss_rate;
      } else {
        fs = friction.force(c.m_eff, read_slip, cap_force);
        out.power_tangential = -fs * slip;
      }
      fs *= c.touching_share;
      out.power_tangential *= c.touching_share;
      out.fx += fs * tx;
      out.fy += fs * ty;
      // Torque of F_S t applied at -l_i n from i (and -F_S t at +l_j n from j): n x t = +1.
      out.torque_i = -c.lever_i * fs;
      out.torque_j = -c.lever_j * fs;
      if constexpr (has_rolling) {
        const double spin = c.omega_i - c.omega_j;
        const double tr = c.touching_share * rolling.torque(spin, fn, c.rolling_radius, c.rolling_inertia);
        out.torque_i += tr;
        out.torque_j -= tr;
        out.power_tangential -= tr * spin;
      }
    }
    return out;
  }
};

}  // namespace chute
