#pragma once
// A head-on collision of two discs under a normal law alone, integrated to high accuracy: what a
// law's constants mean physically (the restitution coefficient e and the contact time t_c), and
// the constants that give a requested e and t_c (contact.restitution, contact.contact_time).
//
// Every law here reduces to one dimensionless problem x'' = -f(x, x') with x(0) = 0, x'(0) = 1,
// by scaling the overlap with v T and time with T, where T is the law's time scale at impact
// speed v and reduced mass M_eff: T = sqrt(M_eff / k_N) for the linear spring and
// T = (M_eff / (k_N sqrt(v)))^{2/5} for Hertz. The damping then has one dimensionless strength:
// c = gamma_N T for a damping gamma_N M_eff dxi/dt, alpha itself for Tsuji's. Linear and Tsuji
// laws therefore have one e at every speed and for every pair; the paper's Hertz law with a
// linear damping does not.

#include <cmath>
#include <limits>
#include <string>

namespace chute {

enum class NormalFamily { hertz, linear, hertz_tsuji };

struct CollisionOutcome {
  double restitution = 0;   // -xi'(end) / xi'(0); 0 when the pair never separates
  double contact_time = 0;  // time with xi > 0; infinite when the pair never separates
  double max_overlap = 0;
  bool separates = false;
};

// The dimensionless collision of a family at damping strength c (see above), clamp: F_N >= 0;
// opening_share: the damping's share while the overlap shrinks (damped_overlap_rate).
// Classical RK4 with a step of 1/20000 of the undamped contact time, shrinking to 1/8^7 of
// that at the end, which is located on the cubic Hermite interpolant of the last step
// (tests/physics/test_contact_models.cpp checks it against the closed form of the linear law and
// a DOP853 table of the Tsuji law, data/reference/tsuji_restitution.csv). A pair still touching
// after 60 units of time (20 undamped contact times) never separates: the paper's constants,
// whose damping's attraction holds the pair.
CollisionOutcome dimensionless_collision(NormalFamily family, double c, bool clamp, double opening_share = 1.0);

// The same collision in SI units for a pair of reduced mass m_eff at impact speed v; `damping`
// is gamma_N (1/s) for hertz and linear, alpha for hertz_tsuji.
CollisionOutcome collision(NormalFamily family, double k_N, double damping, bool clamp, double m_eff, double speed,
                           double opening_share = 1.0);

// The time scale T above.
double collision_time_scale(NormalFamily family, double k_N, double m_eff, double speed);

// The dimensionless damping strength c that gives restitution e (0 < e <= 1), by bisection on the
// monotone e(c); throws std::domain_error when no c up to 1e4 gives an e that small.
double damping_for_restitution(NormalFamily family, double e, bool clamp, double opening_share = 1.0);

}  // namespace chute
