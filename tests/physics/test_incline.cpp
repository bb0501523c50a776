// A single disc on the flat frictional wall of an inclined chute: rolling when
// mu >= tan(alpha)/3 (a = 2/3 g sin alpha for a disc, I = M R^2/2), sliding otherwise
// (a = g (sin alpha - mu cos alpha)).

#include <catch2/catch.hpp>
#include <cmath>

#include "support/test_support.hpp"

using namespace chute;

namespace {

struct Motion { double acceleration, spin_acceleration, lever; };

// Rests the disc at its equilibrium overlap, lets the contact settle, then measures the
// acceleration down the chute from the velocity change over [t1, t2].
Motion roll_down(double angle_deg, double mu, IntegratorKind kind) {
  Scene s;
  s.chute.angle_deg = angle_deg;
  s.chute.length_R = 50;
  s.bed.type = BedType::flat;
  s.bed.effective_mass = BedEffectiveMass::infinite_mass;
  s.contact.mu = mu;
  s.integration.integrator = kind;
  s.integration.dt = 1e-4;
  const double R = s.particles.radius, g = s.chute.gravity, alpha = angle_deg * M_PI / 180;
  const double overlap = std::pow(s.particles.mass * g * std::cos(alpha) / s.contact.k_N, 2.0 / 3.0);
  Discs d = testing::discs_of(1, R, s.particles.mass, s.particles.inertia_factor);
  d.x[0] = 25 * R;
  d.y[0] = R - overlap;
  Engine engine(s, testing::bedless_chute(50 * R), d);
  engine.advance(10000);  // 1 s: the normal contact settles (it is overdamped)
  const double v1 = engine.discs().vx[0], w1 = engine.discs().omega[0], t1 = engine.time();
  engine.advance(20000);
  const double v2 = engine.discs().vx[0], w2 = engine.discs().omega[0], t2 = engine.time();
  REQUIRE(std::abs(engine.discs().y[0] - (R - overlap)) < 1e-3 * R);  // stayed on the wall
  return {(v2 - v1) / (t2 - t1), (w2 - w1) / (t2 - t1), R - overlap / 2};
}

}  // namespace

TEST_CASE("a disc on a frictional incline rolls with a = 2/3 g sin(alpha) when mu >= tan(alpha)/3", "[incline]") {
  const double alpha = 20.0, g = 9.81, s = std::sin(alpha * M_PI / 180);
  for (IntegratorKind kind : {IntegratorKind::gear_3_16, IntegratorKind::velocity_verlet,
                              IntegratorKind::verlet_exact_damping}) {
    INFO(to_string(kind));
    const Motion m = roll_down(alpha, 0.5, kind);  // tan(20 deg)/3 = 0.121 < 0.5
    // Rolling about the contact point at lever l = R - xi/2 (the model's contact point):
    // a = g sin(alpha) / (1 + I/(M l^2)), which is 2/3 g sin(alpha) as xi/R -> 0.
    const double R = 10.0;
    const double exact = g * s / (1 + 0.5 * R * R / (m.lever * m.lever));
    CHECK(-m.acceleration == Approx(exact).epsilon(1e-4));
    CHECK(-m.acceleration == Approx(2.0 / 3.0 * g * s).epsilon(0.01));
    // Rolling: the spin follows the translation, omega' = -a / l (counter-clockwise when moving -x).
    CHECK(m.spin_acceleration == Approx(-m.acceleration / m.lever).epsilon(1e-4));
  }
}

TEST_CASE("a disc on a slippery incline slides with a = g (sin(alpha) - mu cos(alpha))", "[incline]") {
  const double alpha = 20.0, g = 9.81, mu = 0.05;  // below tan(20 deg)/3 = 0.121
  const double a = alpha * M_PI / 180;
  const Motion m = roll_down(alpha, mu, IntegratorKind::gear_3_16);
  CHECK(-m.acceleration == Approx(g * (std::sin(a) - mu * std::cos(a))).epsilon(1e-4));
  // Coulomb torque mu M g cos(alpha) l spins the disc slower than rolling would need.
  const double I = 0.5 * 1.0 * 100.0;
  CHECK(m.spin_acceleration == Approx(mu * g * std::cos(a) * m.lever / I).epsilon(1e-4));
  CHECK(m.spin_acceleration * m.lever < -m.acceleration);
}
