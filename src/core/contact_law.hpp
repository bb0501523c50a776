#pragma once
// The contact force law of Pöschel (1993), eqs. 3-7, as small value types whose capabilities
// are known at compile time. A frictionless law has no tangential part at all, so the kernel
// built from it never reads or writes angular velocities (MercuryDPM's "empty" friction).
// Each part carries everything the kernels ask of it, as a HOOMD-blue evaluator does: the force,
// the elastic force and its energy (the energy ledger, the split method's conservative pass),
// and the exact impulse of its dissipative term over a time h (the split method's
// relaxation, kernel/split_damping.hpp). Signs as in docs/model.md#contact-law-eqs-37; where
// the paper's text slips, the comment says so. The laws a scene can name are registered in
// core/contact_laws.hpp.

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>

#include "core/scene.hpp"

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

// Normal part without damping: the elastic Hertz spring alone (never attractive).
struct HertzElasticNormal {
  double k_N = 0;
  static constexpr bool damps() { return false; }
  static constexpr bool clamps() { return false; }
  static const char* name() { return "hertz-elastic"; }
  [[gnu::always_inline]] double elastic_force(double overlap) const { return hertz_elastic_force(k_N, overlap); }
  double elastic_energy(double overlap) const { return hertz_elastic_energy(k_N, overlap); }
  [[gnu::always_inline]] double force(double, double overlap, double) const { return elastic_force(overlap); }
  // No dissipative term: nothing to relax.
  double damping_impulse(double, double, double, double, double) const { return 0; }
};

// Normal part: Hertz spring with linear normal damping; Clamp removes the attraction that the
// damping term produces while discs separate (F_N >= 0), as most DEM codes do.
template <bool Clamp>
struct HertzDampedNormal {
  double k_N = 0;
  double gamma_N = 0;
  static constexpr bool damps() { return true; }
  static constexpr bool clamps() { return Clamp; }
  static const char* name() { return Clamp ? "hertz-damped-clamped" : "hertz-damped"; }

  [[gnu::always_inline]] double elastic_force(double overlap) const { return hertz_elastic_force(k_N, overlap); }
  double elastic_energy(double overlap) const { return hertz_elastic_energy(k_N, overlap); }
  [[gnu::always_inline]] double force(double m_eff, double overlap, double overlap_rate) const {
    const double f = damped_hertz_normal_force(k_N, gamma_N, m_eff, overlap, overlap_rate);
    if constexpr (Clamp) return f > 0 ? f : 0.0;
    return f;
  }

  // The damping term alone over a time h, solved exactly: the normal relative velocity u of a
  // pair of reduced inverse mass inv_mu decays as u' = -gamma_N M_eff inv_mu u, so
  // u(h) = u0 exp(-gamma_N M_eff inv_mu h); returns the impulse along n that does this. Clamped,
  // the total normal impulse over h stays >= 0: the damping takes back at most the spring's
  // `spring_impulse`.
  double damping_impulse(double u0, double m_eff, double inv_mu, double h, double spring_impulse) const {
    const double u1 = u0 * std::exp(-gamma_N * m_eff * inv_mu * h);
    double p = (u1 - u0) / inv_mu;
    if constexpr (Clamp) p = std::max(p, -spring_impulse);
    return p;
  }
};

// The paper's normal law as a scene names it (contact.normal_law: hertz), in its three forms:
// elastic, damped, damped and clamped (effects.normal_damping, effects.clamp_normal_force).
struct HertzNormalLaw {
  static constexpr std::string_view scene_name = "hertz";
  using Elastic = HertzElasticNormal;
  template <bool Clamp>
  using Damped = HertzDampedNormal<Clamp>;
  static Elastic elastic(const Scene::Contact& c) { return {c.k_N}; }
  template <bool Clamp>
  static Damped<Clamp> damped(const Scene::Contact& c) {
    return {c.k_N, c.gamma_N};
  }
};

struct NoFriction {
  static constexpr bool has_tangential = false;
  static constexpr bool active() { return false; }
  static const char* name() { return "frictionless"; }
};

struct HaffWernerFriction {
  double gamma_S = 0;
  double mu = 0;
  static constexpr bool has_tangential = true;
  static constexpr bool active() { return true; }
  static const char* name() { return "haff-werner"; }
  [[gnu::always_inline]] double force(double m_eff, double slip, double normal_force) const {
    return haff_werner_tangential_force(gamma_S, mu, m_eff, slip, normal_force);
  }
  // The viscous term alone over a time h, solved exactly as damping_impulse does for the normal
  // part: the slip w of inverse mass inv_k (rotation included) decays at gamma_S M_eff inv_k;
  // the impulse is capped by Coulomb's mu |normal impulse over h|.
  double slip_impulse(double w0, double m_eff, double inv_k, double h, double normal_impulse) const {
    const double w1 = w0 * std::exp(-gamma_S * m_eff * inv_k * h);
    const double q = (w1 - w0) / inv_k;
    const double cap = mu * std::abs(normal_impulse);
    return std::clamp(q, -cap, cap);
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
};

struct ContactResponse {
  double fx = 0, fy = 0;           // force on i (j gets the opposite)
  double torque_i = 0, torque_j = 0;
  double power_normal = 0;         // rate of energy loss to normal damping, >= 0 in exact arithmetic
  double power_tangential = 0;     // rate of energy loss to friction, >= 0
};

// Lever arms: the contact point is taken at the centre of the overlap lens, r_i - xi/2 from i's
// centre. The paper uses R; with R the tangential forces' torques would not balance the orbital
// torque of the pair (lever sum 2R != |x_i - x_j|), so a free pair would not conserve angular
// momentum. With r - xi/2 the two arms add up to the centre distance exactly.
[[gnu::always_inline]] inline double contact_lever(double radius, double overlap) { return radius - 0.5 * overlap; }

template <class Normal, class Friction>
struct ContactLaw {
  Normal normal;
  Friction friction;
  static constexpr bool uses_rotation = Friction::has_tangential;

  static std::string name() { return std::string(Normal::name()) + "+" + Friction::name(); }

  // Eqs. 3-6. t = (-n_y, n_x); the slip at the contact point is
  //   v_t = (v_i - v_j).t - (l_i w_i + l_j w_j)
  // (the paper's eq. 6 writes R (w_i - w_j): a sign slip, since surface velocities of two discs
  // spinning the same way oppose each other at their contact).
  // Always inlined: the pair loop vectorises only with the law inside it.
  [[gnu::always_inline]] ContactResponse respond(const ContactKinematics& c) const {
    ContactResponse out;
    const double overlap_rate = -(c.dvx * c.nx + c.dvy * c.ny);
    const double fn = normal.force(c.m_eff, c.overlap, overlap_rate);
    // Exact for clamped and unclamped: loss = (F_N - elastic force) xi_dot.
    out.power_normal = (fn - normal.elastic_force(c.overlap)) * overlap_rate;
    out.fx = fn * c.nx;
    out.fy = fn * c.ny;
    if constexpr (Friction::has_tangential) {
      const double tx = -c.ny, ty = c.nx;
      const double slip = c.dvx * tx + c.dvy * ty - (c.lever_i * c.omega_i + c.lever_j * c.omega_j);
      const double fs = friction.force(c.m_eff, slip, fn);
      out.fx += fs * tx;
      out.fy += fs * ty;
      // Torque of F_S t applied at -l_i n from i (and -F_S t at +l_j n from j): n x t = +1.
      out.torque_i = -c.lever_i * fs;
      out.torque_j = -c.lever_j * fs;
      out.power_tangential = -fs * slip;
    }
    return out;
  }
};

}  // namespace chute
