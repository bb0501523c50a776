// Contact force and torque against hand-computed values (eqs. 3-7), each sign case; the
// rolling-without-slip and conservation properties that fix the signs of eq. 6.

#include <catch2/catch.hpp>
#include <cmath>

#include "kernel/chute_forces.hpp"
#include "core/contact_law.hpp"
#include "support/test_support.hpp"

using namespace chute;

namespace {
using PaperLaw = ContactLaw<HertzNormal, HaffWernerFriction>;
const PaperLaw kPaperLaw{{100.0, 1000.0, false}, {300.0, 0.5}};
const PaperLaw kPaperLawClamped{{100.0, 1000.0, true}, {300.0, 0.5}};

// i directly above j, overlap 0.1 m, radii 1 m, M_eff = 0.5 kg.
ContactKinematics vertical_contact(double dvx, double dvy, double wi, double wj) {
  const double overlap = 0.1;
  return {0.0, 1.0, overlap, dvx, dvy, wi, wj, contact_lever(1.0, overlap), contact_lever(1.0, overlap), 0.5};
}
}  // namespace

TEST_CASE("normal force: Hertz spring plus damping - approaching and separating", "[contact]") {
  const double spring = 100.0 * std::pow(0.1, 1.5);  // 3.16228 N
  SECTION("approaching: damping adds to the repulsion") {
    const auto r = kPaperLaw.respond(vertical_contact(0, -0.5, 0, 0));
    // xi_dot = +0.5 m/s: F_N = 3.16228 + 1000 * 0.5 * 0.5 = 253.16228 N along +n.
    CHECK(r.fx == Approx(0).margin(1e-12));
    CHECK(r.fy == Approx(spring + 250.0).epsilon(1e-12));
    CHECK(r.power_normal == Approx(1000 * 0.5 * 0.25).epsilon(1e-12));  // gamma M_eff xi_dot^2
  }
  SECTION("separating: the literal law attracts") {
    const auto r = kPaperLaw.respond(vertical_contact(0, 0.5, 0, 0));
    CHECK(r.fy == Approx(spring - 250.0).epsilon(1e-12));
    CHECK(r.fy < 0);
    CHECK(r.power_normal == Approx(125.0).epsilon(1e-12));
  }
  SECTION("separating with the clamp: no force, the spring's energy is what is lost") {
    const auto r = kPaperLawClamped.respond(vertical_contact(0, 0.5, 0, 0));
    CHECK(r.fy == 0.0);
    // loss rate = (F_N - k xi^1.5) xi_dot = -3.16228 * (-0.5)
    CHECK(r.power_normal == Approx(spring * 0.5).epsilon(1e-12));
  }
  SECTION("at rest: pure Hertz") {
    const auto r = kPaperLaw.respond(vertical_contact(0, 0, 0, 0));
    CHECK(r.fy == Approx(spring).epsilon(1e-12));
    CHECK(r.power_normal == 0.0);
  }
}

TEST_CASE("tangential force: viscous branch - Coulomb branch - torque signs", "[contact]") {
  // n = (0,1) so t = (-1, 0). Lever arms 1 - 0.05 = 0.95 m.
  const double lever = 0.95;
  SECTION("small slip: viscous, opposite to the slip") {
    // dvx = -0.01: slip v_t = dv.t = +0.01 m/s. F_S = -300 * 0.5 * 0.01 = -1.5 N along t,
    // i.e. +1.5 N along x. Normal force at rest 3.162 N, cap 1.58 N: viscous wins.
    const auto r = kPaperLaw.respond(vertical_contact(-0.01, 0, 0, 0));
    CHECK(r.fx == Approx(1.5).epsilon(1e-12));
    CHECK(r.torque_i == Approx(-lever * -1.5).epsilon(1e-12));
    CHECK(r.torque_j == Approx(-lever * -1.5).epsilon(1e-12));
    CHECK(r.power_tangential == Approx(1.5 * 0.01).epsilon(1e-12));
  }
  SECTION("large slip: Coulomb cap mu |F_N|") {
    const double cap = 0.5 * 100.0 * std::pow(0.1, 1.5);
    const auto r = kPaperLaw.respond(vertical_contact(1.0, 0, 0, 0));  // slip -1 m/s
    CHECK(r.fx == Approx(-cap).epsilon(1e-12));  // F_S = +cap along t = (-1,0)
    CHECK(r.torque_i == Approx(-lever * cap).epsilon(1e-12));
  }
  SECTION("the cap uses |F_N| also while the damping attracts") {
    const auto r = kPaperLaw.respond(vertical_contact(1.0, 0.5, 0, 0));
    const double fn = 100.0 * std::pow(0.1, 1.5) - 250.0;
    CHECK(r.fx == Approx(-0.5 * std::abs(fn)).epsilon(1e-12));
  }
  SECTION("spin alone: slip -(l_i w_i + l_j w_j)") {
    // w_i = w_j = 0.01: both surfaces move the same way relative to each other at the contact,
    // slip = -0.95*0.02 = -0.019 m/s, F_S = +300*0.5*0.019 = 2.85 N capped at 1.581 N.
    const auto r = kPaperLaw.respond(vertical_contact(0, 0, 0.01, 0.01));
    const double cap = 0.5 * 100.0 * std::pow(0.1, 1.5);
    CHECK(r.fx == Approx(-cap).epsilon(1e-12));
    CHECK(r.torque_i == Approx(-lever * cap).epsilon(1e-12));
    CHECK(r.torque_i < 0);  // friction slows the spin
  }
  SECTION("counter-rotating discs roll on each other: no slip, no force") {
    const auto r = kPaperLaw.respond(vertical_contact(0, 0, 0.3, -0.3));
    CHECK(r.fx == 0.0);
    CHECK(r.torque_i == 0.0);
    CHECK(r.power_tangential == 0.0);
  }
}

TEST_CASE("a disc rolling without slip on a fixed bed disc feels no tangential force", "[contact]") {
  // Flow disc i (R = 1) resting on a fixed bed disc at 40 degrees from the vertical.
  const double overlap = 0.02, r_i = 1.0, r_bed = 0.66;
  const double angle = 40.0 * M_PI / 180.0;
  const double nx = std::sin(angle), ny = std::cos(angle);
  const double tx = -ny, ty = nx;
  const double lever = contact_lever(r_i, overlap);
  const double w = 2.7;                 // spin of i
  const double speed = lever * w;       // v.t that cancels the contact-point velocity
  ContactKinematics c{nx, ny, overlap, speed * tx, speed * ty, w, 0.0, lever,
                      contact_lever(r_bed, overlap), 1.0};
  const auto r = kPaperLaw.respond(c);
  const double fn = 100.0 * std::pow(overlap, 1.5);
  CHECK(r.fx == Approx(fn * nx).epsilon(1e-12));
  CHECK(r.fy == Approx(fn * ny).epsilon(1e-12));
  // Zero up to the round-off of v.t - l w (|v| ~ 2.7 m/s): the viscous branch sees ~1e-16 m/s.
  CHECK(std::abs(r.torque_i) < 1e-12);
  CHECK(std::abs(r.power_tangential) < 1e-12);
}

TEST_CASE("pair forces obey Newton's third law and balance the pair's angular momentum", "[contact]") {
  Scene s = testing::free_box_scene();
  Discs d = testing::discs_of(2, 10.0, 1.0);
  d.x = {100.0, 115.0};
  d.y = {50.0, 62.0};  // distance 19.21 m, overlap 0.79 m
  d.vx = {0.3, -0.2};
  d.vy = {-0.1, 0.4};
  d.omega = {0.05, -0.02};
  const double length = 400.0;
  ForceSetup setup;
  setup.length = length;
  setup.cell_size = 20.0;
  ChuteForces<PaperLaw> forces(kPaperLaw, BedDiscs{}, setup);
  forces(d);
  CHECK(d.fx[0] == Approx(-d.fx[1]).epsilon(1e-14));
  CHECK(d.fy[0] == Approx(-d.fy[1]).epsilon(1e-14));
  CHECK(std::abs(d.fx[0]) + std::abs(d.fy[0]) > 1.0);
  // Orbital torque of the pair force plus the two spin torques vanish: dL/dt = 0.
  const double orbital = d.x[0] * d.fy[0] - d.y[0] * d.fx[0] + d.x[1] * d.fy[1] - d.y[1] * d.fx[1];
  CHECK(std::abs(d.torque[0]) > 1e-3);
  CHECK(orbital + d.torque[0] + d.torque[1] == Approx(0).margin(1e-10 * std::abs(orbital)));
}

TEST_CASE("a free colliding pair conserves linear and angular momentum to round-off", "[contact][conservation]") {
  for (IntegratorKind kind : {IntegratorKind::gear_3_16, IntegratorKind::velocity_verlet,
                              IntegratorKind::verlet_exact_damping}) {
    Scene s = testing::free_box_scene();
    s.integration.integrator = kind;
    s.contact.gamma_N = 5.0;  // weak damping, so the pair separates again
    const double length = 400.0;
    Discs d = testing::discs_of(2, 10.0, 1.0);
    d.x = {170.0, 192.0};
    d.y = {100.0, 108.0};  // oblique impact
    d.vx = {1.0, -1.0};
    d.vy = {0.0, 0.0};
    d.omega = {0.2, -0.05};
    Engine engine(s, testing::bedless_chute(length), d);
    auto momentum = [&](const Discs& q) {
      double px = 0, py = 0, l = 0;
      for (std::size_t i = 0; i < 2; ++i) {
        const double x = testing::unwrapped_x(q, i, length);
        px += q.mass[i] * q.vx[i];
        py += q.mass[i] * q.vy[i];
        l += q.mass[i] * (x * q.vy[i] - q.y[i] * q.vx[i]) + q.inertia[i] * q.omega[i];
      }
      return std::array<double, 3>{px, py, l};
    };
    const auto before = momentum(engine.discs());
    constexpr int kChunks = 400, kChunk = 100;
    double max_overlap = 0;
    for (int k = 0; k < kChunks; ++k) {
      engine.advance(kChunk);
      max_overlap = std::max(max_overlap, engine.max_overlap_ratio());
    }
    const auto after = momentum(engine.discs());
    INFO("integrator " << to_string(kind));
    CHECK(max_overlap > 0.01);  // they really collided
    CHECK(after[0] == Approx(before[0]).margin(1e-12));
    CHECK(after[1] == Approx(before[1]).margin(1e-12));
    // Round-off bound: each step adds terms of size ~ sum m |x| |v| + I |w| ~ 410 kg m^2/s with
    // relative error ~ eps; a lever arm of R instead of r - xi/2 would leave xi F_S t_c ~ 0.1.
    const double scale = 410.0, steps = kChunks * kChunk;
    CHECK(std::abs(after[2] - before[2]) < scale * 2.2e-16 * steps);
    // The spins changed: friction acted, so the balance above was not trivial.
    CHECK(std::abs(engine.discs().omega[0] - 0.2) > 1e-3);
  }
}
