// integration.contact_onset: a head-on collision with damping whose touch falls at any place
// inside a step. Sampled, velocity Verlet's restitution error depends on that place and is of
// first order in dt; resolved, it is the same at every place and of second order. Gear's is of
// second order either way (docs/model.md#contact-onset).

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/contact_law.hpp"
#include "core/errors.hpp"
#include "run/engine.hpp"
#include "scene/scene_loader.hpp"
#include "support/test_support.hpp"

using namespace chute;

namespace {

// The pair: k_N = 1e5 N/m, gamma_N = 100 1/s, M = 1 kg (M_eff = 0.5 kg), linear law: a
// damped oscillator xi'' = -w^2 xi - 2 b xi' with b = gamma_N / 2, released at the half period of
// its damped frequency wd, so e = exp(-b pi / wd) and t_c = pi / wd.
constexpr double kStiffness = 1e5, kDamping = 100.0, kMassEff = 0.5;
double damped_frequency() { return std::sqrt(kStiffness / kMassEff - 0.25 * kDamping * kDamping); }
double contact_time() { return M_PI / damped_frequency(); }
double exact_restitution() { return std::exp(-0.5 * kDamping * contact_time()); }

Scene pair_scene(IntegratorKind kind, ContactOnset onset, double dt) {
  Scene s = testing::free_box_scene();
  s.contact.normal_law = "linear";
  s.contact.k_N = kStiffness;
  s.contact.gamma_N = kDamping;
  s.effects.normal_damping = true;
  s.effects.friction = FrictionLaw::none;
  s.effects.rotation = false;
  s.integration.integrator = kind;
  s.integration.dt = dt;
  s.integration.contact_onset = onset;
  return s;
}

// The relative error of the restitution when the touch falls a fraction `phase` into a step.
double restitution_error(IntegratorKind kind, ContactOnset onset, double dt, double phase) {
  const Scene s = pair_scene(kind, onset, dt);
  const double speed = 1.0, gap = (3.0 + phase) * dt * speed;
  Discs d = testing::discs_of(2, 10.0, 1.0);
  d.x = {100.0, 120.0 + gap};
  d.y = {50.0, 50.0};
  d.vx = {0.5 * speed, -0.5 * speed};
  Engine engine(s, testing::bedless_chute(400.0), d);
  engine.advance(std::lround((gap / speed + 2.0 * contact_time()) / dt));
  const Discs& q = engine.discs();
  REQUIRE(q.x[1] - q.x[0] > 20.0);  // apart again
  const double e = (q.vx[1] - q.vx[0]) / speed;
  return std::abs(e - exact_restitution()) / exact_restitution();
}

struct PhaseScan {
  double smallest = INFINITY, largest = 0;
};
PhaseScan scan_phases(IntegratorKind kind, ContactOnset onset, double dt) {
  PhaseScan out;
  for (int k = 0; k < 8; ++k) {
    const double err = restitution_error(kind, onset, dt, (k + 0.5) / 8.0);
    out.smallest = std::min(out.smallest, err);
    out.largest = std::max(out.largest, err);
  }
  return out;
}

}  // namespace

TEST_CASE("the onset share: the part of the step around a sample spent in contact", "[onset]") {
  const double h = 0.5e-3;
  CHECK(onset_damping_share(0.1, 2.0, h) == 1.0);   // in contact all the window: exactly 1
  CHECK(onset_damping_share(-0.1, 2.0, h) == 0.0);  // apart all the window
  CHECK(onset_damping_share(0.0, 2.0, h) == Approx(0.5));
  // xi = -h |rate| / 2: the touch a quarter of the window from its end.
  CHECK(onset_damping_share(-0.5e-3, 2.0, h) == Approx(0.25));
  CHECK(onset_damping_share(-0.5e-3, -2.0, h) == Approx(0.25));  // a release: the same, either sign
  CHECK(onset_damping_share(0.0, 0.0, h) == 0.0);                 // at rest, just not touching
  CHECK(onset_damping_share(1e-9, 0.0, h) == 1.0);
  // h = 0 is the sample itself.
  CHECK(onset_damping_share(1e-9, 2.0, 0.0) == 1.0);
  CHECK(onset_damping_share(-1e-9, 2.0, 0.0) == 0.0);
}

TEST_CASE("a sampled onset: velocity Verlet's restitution error depends on the touch's phase", "[onset]") {
  const double dt = contact_time() / 1000.0;
  const PhaseScan sampled = scan_phases(IntegratorKind::velocity_verlet, ContactOnset::sampled, dt);
  CHECK(sampled.largest > 2.0 * sampled.smallest);
  CHECK(sampled.largest > 1e-4);
}

TEST_CASE("a resolved onset: velocity Verlet's restitution error is of second order at every phase", "[onset]") {
  const double coarse = contact_time() / 250.0, fine = contact_time() / 1000.0;
  const PhaseScan a = scan_phases(IntegratorKind::velocity_verlet, ContactOnset::resolved, coarse);
  const PhaseScan b = scan_phases(IntegratorKind::velocity_verlet, ContactOnset::resolved, fine);
  INFO("coarse " << a.smallest << " .. " << a.largest << ", fine " << b.smallest << " .. " << b.largest);
  CHECK(a.largest < 1.2 * a.smallest);  // the phase no longer matters
  CHECK(b.largest < 1.2 * b.smallest);
  const double slope = std::log(a.largest / b.largest) / std::log(4.0);
  CHECK(slope == Approx(2.0).margin(0.2));
  // and far below the sampled error at the same step
  const PhaseScan sampled = scan_phases(IntegratorKind::velocity_verlet, ContactOnset::sampled, fine);
  CHECK(b.largest < 0.05 * sampled.largest);
}

TEST_CASE("Gear's restitution error is of second order at every phase, sampled or resolved", "[onset]") {
  // Gear evaluates the forces at the predicted state and its corrector spreads the jump of the
  // damping over the Nordsieck vector: its error neither depends on the phase nor has a first-order
  // part, and the resolved onset leaves it as it is (bench/onset_scan.py measures the same).
  const double coarse = contact_time() / 250.0, fine = contact_time() / 1000.0;
  for (IntegratorKind kind : {IntegratorKind::gear_3_16, IntegratorKind::gear_3_20}) {
    const PhaseScan sampled = scan_phases(kind, ContactOnset::sampled, fine);
    const PhaseScan resolved = scan_phases(kind, ContactOnset::resolved, fine);
    const PhaseScan sampled_coarse = scan_phases(kind, ContactOnset::sampled, coarse);
    INFO("sampled " << sampled.smallest << " .. " << sampled.largest << ", resolved " << resolved.smallest << " .. "
                    << resolved.largest << ", coarse " << sampled_coarse.largest);
    CHECK(sampled.largest < 1.2 * sampled.smallest);
    CHECK(std::log(sampled_coarse.largest / sampled.largest) / std::log(4.0) == Approx(2.0).margin(0.2));
    CHECK(resolved.largest == Approx(sampled.largest).epsilon(0.1));
    CHECK(sampled.largest < 1e-6);
  }
}

TEST_CASE("integration.contact_onset: resolved is refused for the split method", "[onset][scene_loader]") {
  const std::string yaml =
      "chute: {angle_deg: 0, length_R: 40, gravity: 0}\n"
      "bed: {type: none}\n"
      "particles: {count: 2, radius: 10.0, mass: 1.0}\n"
      "effects: {normal_damping: true}\n"
      "integration: {integrator: verlet-exact-damping, dt: 1.0e-4, steps: 10, contact_onset: resolved}\n";
  try {
    load_scene_text(yaml, "scene.yaml", {});
    FAIL("the scene loaded");
  } catch (const SceneError& e) {
    CHECK(e.key() == "integration.contact_onset");
    CHECK_THAT(e.what(), Catch::Matchers::Contains("valid: sampled"));
  }
  CHECK(load_scene_text(yaml, "scene.yaml", {"integration.integrator=velocity-verlet"}).scene.integration.contact_onset ==
        ContactOnset::resolved);
}
