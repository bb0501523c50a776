// The readings of the paper's open choices (docs/model.md#open-choices), each against what it
// must do: a closed form, an exact zero, or the contact force it names. The defaults are the
// physical reading; these tests hold the other side of each choice.

#include <catch2/catch.hpp>
#include <cmath>

#include "core/contact_law.hpp"
#include "core/contacts.hpp"
#include "core/normal_collision.hpp"
#include "kernel/chute_forces.hpp"
#include "run/engine.hpp"
#include "support/test_support.hpp"

using namespace chute;

namespace {

using PaperLaw = ContactLaw<HertzNormal, HaffWernerFriction>;

// The linear spring-dashpot damped only while the contact closes: a damped oscillator
// x'' = -w^2 x - 2 b x' up to the turning point, then an undamped release, so the exit speed is
// w x_max: e = (w / w_d) exp(-b t*) sin(w_d t*), with tan(w_d t*) = w_d / b.
double closing_only_restitution(double k_N, double gamma_N, double m_eff) {
  const double w = std::sqrt(k_N / m_eff), b = 0.5 * gamma_N, wd = std::sqrt(w * w - b * b);
  const double turn = std::atan2(wd, b) / wd;
  return w / wd * std::exp(-b * turn) * std::sin(wd * turn);
}

Scene linear_pair_scene(IntegratorKind kind, DampingPhase phase) {
  Scene s = testing::free_box_scene();
  s.contact.normal_law = "linear";
  s.contact.k_N = 1000.0;  // N/m: w = 44.7 1/s for M_eff = 0.5 kg
  s.contact.gamma_N = 20.0;
  s.effects.friction = FrictionLaw::none;
  s.effects.rotation = false;
  s.effects.damping_phase = phase;
  s.integration.integrator = kind;
  s.integration.dt = 1e-5;
  return s;
}

// Head-on: two discs approach at 1 m/s each; the relative speed after they part over before.
double engine_restitution(const Scene& s) {
  Discs d = testing::discs_of(2, 10.0, 1.0);
  d.x = {100.0, 120.05};  // touching after 0.05 s
  d.y = {50.0, 50.0};
  const double approach_speed = 1.0;
  d.vx = {0.5 * approach_speed, -0.5 * approach_speed};
  Engine engine(s, testing::bedless_chute(400.0), d);
  engine.advance(std::lround(0.3 / s.integration.dt));  // t_c ~ 0.07 s; the pair is apart by then
  const Discs& q = engine.discs();
  REQUIRE(q.x[1] - q.x[0] > 20.0);
  return (q.vx[1] - q.vx[0]) / approach_speed;
}

}  // namespace

TEST_CASE("damping only while closing: a head-on restitution of the closed form, and no attraction", "[readings]") {
  const double e_exact = closing_only_restitution(1000.0, 20.0, 0.5);
  const double e_always = std::exp(-10.0 * M_PI / std::sqrt(2000.0 - 100.0));  // damped in both halves
  REQUIRE(e_exact > e_always + 0.05);  // the reading matters here
  // The collision solver of contact.restitution and the summary.
  const CollisionOutcome o = collision(NormalFamily::linear, 1000.0, 20.0, false, 0.5, 1.0, 0.0);
  CHECK(o.restitution == Approx(e_exact).epsilon(1e-6));
  for (IntegratorKind kind : {IntegratorKind::gear_3_20, IntegratorKind::velocity_verlet,
                              IntegratorKind::verlet_exact_damping}) {
    INFO(to_string(kind));
    CHECK(engine_restitution(linear_pair_scene(kind, DampingPhase::closing)) == Approx(e_exact).epsilon(2e-3));
    CHECK(engine_restitution(linear_pair_scene(kind, DampingPhase::always)) == Approx(e_always).epsilon(2e-3));
  }
  // While it opens the force is the spring's alone: repulsive, never the damping's pull.
  HertzNormal law{100.0, 1000.0, false};
  law.opening_share = 0.0;
  CHECK(law.force(0.5, 0.1, -0.5) == hertz_elastic_force(100.0, 0.1));
  CHECK(law.force(0.5, 0.1, +0.5) == hertz_elastic_force(100.0, 0.1) + 250.0);
  // The split method's relaxation of the same: nothing while opening, the exact decay while closing.
  auto relaxed = [&](double u0) {  // M_eff 0.5 kg, inverse reduced mass 2 /kg, over 1 ms, spring impulse 1 N s
    return damping_impulse_with(damping_decay(law.damping_rate(0.5, 0.1), 2.0, 1e-3, law.opening_share), u0, 2.0, 1.0,
                                law.clamp);
  };
  CHECK(relaxed(+0.3) == 0.0);
  CHECK(relaxed(-0.3) ==
        Approx((-0.3 * std::exp(-1000.0 * 0.5 * 2.0 * 1e-3) + 0.3) / 2.0).epsilon(1e-14));
}

TEST_CASE("eq. 6 as printed: two discs spinning alike do not rub, two rolling on each other do", "[readings]") {
  PaperLaw physical{{100.0, 1000.0, false}, {300.0, 0.5}};
  PaperLaw printed = physical;
  printed.reading.partner_spin_sign = -1.0;
  // i beside j (n = +x, t = +y), pressed, at rest; the levers 1 - 0.05 m.
  const double overlap = 0.1, lever = contact_lever(1.0, overlap);
  auto spinning = [&](double wi, double wj) {
    return ContactKinematics{1.0, 0.0, overlap, 0.0, 0.0, wi, wj, lever, lever, 0.5};
  };
  // Alike: their surfaces move against each other at the contact (slip -2 l w).
  CHECK(physical.respond(spinning(0.01, 0.01)).torque_i != 0.0);
  CHECK(printed.respond(spinning(0.01, 0.01)).torque_i == 0.0);
  // Opposite, like gears: no slip, physically; as printed the slip is -2 l w.
  CHECK(std::abs(physical.respond(spinning(0.01, -0.01)).torque_i) < 1e-15);
  CHECK(printed.respond(spinning(0.01, -0.01)).torque_i == physical.respond(spinning(0.01, 0.01)).torque_i);

  // In a run: the pair spinning alike keeps its spins to the bit, for every integrator.
  for (IntegratorKind kind : {IntegratorKind::gear_3_16, IntegratorKind::velocity_verlet,
                              IntegratorKind::verlet_exact_damping}) {
    INFO(to_string(kind));
    for (SlipReading reading : {SlipReading::as_printed, SlipReading::physical}) {
      Scene s = testing::free_box_scene();
      s.effects.slip = reading;
      s.integration.integrator = kind;
      s.integration.dt = 1e-5;
      Discs d = testing::discs_of(2, 10.0, 1.0);
      d.x = {100.0, 119.5};  // pressed 0.5 m along x: the pair force stays along x
      d.y = {50.0, 50.0};
      d.omega = {0.2, 0.2};
      Engine engine(s, testing::bedless_chute(400.0), d);
      engine.advance(200);
      if (reading == SlipReading::as_printed) {
        CHECK(engine.discs().omega[0] == 0.2);
        CHECK(engine.discs().omega[1] == 0.2);
      } else {
        CHECK(engine.discs().omega[0] < 0.2 - 1e-4);  // friction slows the rubbing spins
      }
    }
    // Spinning like gears, as printed: a force against a slip that is not the contact point's.
    // It can do positive work; the ledger books the work on the real slip, so the energy
    // balance still closes to the integration error.
    Scene s = testing::free_box_scene();
    s.effects.slip = SlipReading::as_printed;
    s.integration.integrator = kind;
    s.integration.dt = 1e-5;
    Discs d = testing::discs_of(2, 10.0, 1.0);
    d.x = {100.0, 119.5};
    d.y = {50.0, 50.0};
    d.omega = {0.2, -0.2};
    Engine engine(s, testing::bedless_chute(400.0), d);
    auto total = [&] {
      const EnergySample e = engine.energy();
      return e.kinetic_translational + e.kinetic_rotational + e.elastic + engine.ledger().normal +
             engine.ledger().tangential;
    };
    const double before = total(), spin_before = engine.energy().kinetic_rotational;
    engine.advance(2000);
    CHECK(std::abs(engine.energy().kinetic_rotational - spin_before) > 1e-4 * spin_before);  // the force acted
    CHECK(total() == Approx(before).epsilon(1e-6));
  }
}

TEST_CASE("the Coulomb cap on the elastic force, and the lever R", "[readings]") {
  PaperLaw law{{100.0, 1000.0, false}, {300.0, 0.5}};
  // i above j (n = +y, t = -x), separating at 0.5 m/s while sliding fast along x.
  const double overlap = 0.1, spring = hertz_elastic_force(100.0, overlap);
  const ContactKinematics c{0.0, 1.0, overlap, 5.0, 0.5, 0.0, 0.0, contact_lever(1.0, overlap),
                            contact_lever(1.0, overlap), 0.5};
  // Total: |F_N| = |3.16 - 250| N, so the cap is 0.5 x 246.8 N; elastic: 0.5 x 3.16 N.
  CHECK(std::abs(law.respond(c).fx) == Approx(0.5 * (250.0 - spring)).epsilon(1e-12));
  law.reading.cap_on_elastic = 1.0;
  CHECK(std::abs(law.respond(c).fx) == 0.5 * spring);

  // The lever R (lever_overlap_share 0): torque -R F_S on a disc of radius 10 m on a fixed bed disc.
  for (double share : {0.5, 0.0}) {
    PaperLaw sliding{{100.0, 1000.0, false}, {300.0, 0.5}};
    ForceSetup setup;
    setup.length = 400.0;
    setup.cell_size = 20.0;
    setup.bed_mass = 1.0;
    setup.lever_overlap_share = share;
    BedDiscs bed;
    bed.x = {100.0};
    bed.y = {0.0};
    bed.radius = {6.6};
    ChuteForces<PaperLaw> forces(sliding, bed, setup);
    Discs d = testing::discs_of(1, 10.0, 1.0);
    d.x = {100.0};
    d.y = {16.0};  // overlap 0.6 m
    d.vx = {2.0};
    forces(d);
    const double tangential = d.fx[0];  // the bed pair's force along x is its tangential force
    REQUIRE(std::abs(tangential) > 0.1);
    const double lever = share == 0.0 ? 10.0 : 10.0 - 0.3;
    CHECK(d.torque[0] == Approx(lever * tangential).epsilon(1e-12));
  }
}

TEST_CASE("a frictionless bed never spins a disc; a bed of half the mass damps with M_eff = M/3", "[readings]") {
  for (IntegratorKind kind : {IntegratorKind::gear_3_16, IntegratorKind::velocity_verlet,
                              IntegratorKind::verlet_exact_damping}) {
    INFO(to_string(kind));
    for (bool bed_friction : {false, true}) {
      Scene s;
      s.bed.type = BedType::smooth;
      s.bed.friction = bed_friction;
      s.chute.length_R = 25;
      s.integration.integrator = kind;
      s.integration.dt = kind == IntegratorKind::gear_3_16 ? 5e-5 : 1e-4;
      Discs d = testing::discs_of(1, 10.0, 1.0);
      d.x = {123.4};
      d.y = {16.0};
      d.vx = {-3.0};
      Engine engine(s, build_chute(s), d);
      engine.advance(std::lround(2.0 / s.integration.dt));
      REQUIRE_FALSE(engine.trip().tripped());
      if (!bed_friction) {
        CHECK(engine.discs().omega[0] == 0.0);
        CHECK(engine.ledger().tangential == 0.0);
      } else {
        CHECK(std::abs(engine.discs().omega[0]) > 1e-3);
      }
    }
  }
  // On the flat wall, pressed 0.2 m and closing at 1 m/s: F_N = k xi^1.5 + gamma_N M_eff xi_dot.
  for (auto [mass, m_eff] : {std::pair{BedEffectiveMass::same_as_flow, 0.5}, std::pair{BedEffectiveMass::infinite_mass, 1.0},
                             std::pair{BedEffectiveMass::half_flow_mass, 1.0 / 3.0}}) {
    Scene s;
    s.bed.type = BedType::flat;
    s.bed.effective_mass = mass;
    s.chute.gravity = 0;
    s.chute.length_R = 25;
    s.integration.integrator = IntegratorKind::velocity_verlet;
    Discs d = testing::discs_of(1, 10.0, 1.0);
    d.x = {100.0};
    d.y = {9.8};
    d.vy = {-1.0};
    Engine engine(s, build_chute(s), d);
    ContactList contacts;
    engine.contacts(contacts);
    REQUIRE(contacts.size() == 1);
    CHECK(contacts[0].normal_force == Approx(hertz_elastic_force(100.0, 0.2) + 1000.0 * m_eff * 1.0).epsilon(1e-12));
  }
}
