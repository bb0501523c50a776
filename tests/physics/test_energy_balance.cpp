// docs/model.md's energy bookkeeping on a short chute run: T + T_r + E_el + U + E_dissipated is
// conserved by the exact dynamics, so its drift is the integration error and must shrink with dt.

#include <catch2/catch.hpp>
#include <cmath>

#include "run/engine.hpp"

using namespace chute;

namespace {

struct Balance {
  double worst_residual = 0;  // max over the run of |E(t) - E(0)|
  double dissipated = 0;      // at the end
  double rotational_peak = 0;
};

// 60 discs fall from the lattice onto the smooth bed and flow: impacts, a dense packing,
// friction and rotation all take part within 5 s.
Balance run_balance(IntegratorKind kind, double dt, BedType bed = BedType::smooth) {
  Scene s;
  s.particles.count = 60;
  s.chute.length_R = 20;
  s.bed.type = bed;
  s.integration.integrator = kind;
  s.integration.dt = dt;
  Engine engine = make_engine(s);
  const double start = engine.energy().total();
  Balance b;
  const long samples = 50, steps = std::lround(5.0 / dt);
  for (long k = 0; k < samples; ++k) {
    engine.advance(steps / samples);
    const EnergySample e = engine.energy();
    REQUIRE(std::isfinite(e.total()));
    b.worst_residual = std::max(b.worst_residual, std::abs(e.total() - start));
    b.dissipated = e.dissipated_normal + e.dissipated_tangential;
    b.rotational_peak = std::max(b.rotational_peak, e.kinetic_rotational);
  }
  return b;
}

}  // namespace

TEST_CASE("energy balance closes on a short chute run and converges with dt", "[energy]") {
  SECTION("velocity Verlet: first order, 2% of the dissipated energy at dt = 1e-4 s") {
    // Measured: 1.6% at 1e-4 s, 0.8% at 5e-5 s. First order because the damping force sees the
    // half-step velocity (tests/physics/test_integrators.cpp) and forces switch on at every impact.
    const Balance coarse = run_balance(IntegratorKind::velocity_verlet, 1e-4);
    const Balance fine = run_balance(IntegratorKind::velocity_verlet, 5e-5);
    CHECK(coarse.dissipated > 1e4);  // the run really dissipated (J)
    CHECK(coarse.rotational_peak > 1.0);
    CHECK(coarse.worst_residual < 0.02 * coarse.dissipated);
    CHECK(coarse.worst_residual / fine.worst_residual == Approx(2.0).margin(0.4));
  }
  SECTION("Gear: below 0.1% of the dissipated energy at dt = 5e-5 s") {
    // Measured 0.053%. (At dt = 1e-4 s, gamma_N dt = 0.1, this packing already blows up with
    // Gear: see docs/model.md.)
    const Balance b = run_balance(IntegratorKind::gear_3_16, 5e-5);
    CHECK(b.dissipated > 1e4);
    CHECK(b.worst_residual < 1e-3 * b.dissipated);
  }
  SECTION("verlet-exact-damping at the paper's dt = 1e-3 s (gamma_N dt = 1): stable, balance to 1e-4") {
    // Explicit methods blow this packing up at gamma_N dt >= 0.1 (docs/model.md). The split
    // method removes exactly the kinetic energy its relaxations take, so the residual meters
    // only the Verlet part (measured 1e-6 here).
    const Balance b = run_balance(IntegratorKind::verlet_exact_damping, 1e-3);
    CHECK(b.dissipated > 1e4);
    CHECK(b.worst_residual < 1e-4 * b.dissipated);
    const Balance doubled = run_balance(IntegratorKind::verlet_exact_damping, 2e-3);
    CHECK(doubled.worst_residual < 1e-4 * doubled.dissipated);
  }
  SECTION("rough bed, Verlet") {
    const Balance b = run_balance(IntegratorKind::velocity_verlet, 1e-4, BedType::rough);
    CHECK(b.dissipated > 1e4);
    CHECK(b.worst_residual < 0.02 * b.dissipated);
  }
}
