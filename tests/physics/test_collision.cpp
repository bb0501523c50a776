// Binary head-on collision: contact time and restitution coefficient of the simulator against
// an independent high-accuracy solution of the same 1D contact ODE.

#include <catch2/catch.hpp>

#include <fstream>
#include <sstream>
#include <vector>

#include "support/collision_reference.hpp"
#include "support/test_support.hpp"

using namespace chute;

namespace {

struct Measured {
  double contact_time, restitution;
  bool separated;
};

// Discs of radius R approach head-on along x at relative speed v; the engine is stepped one
// step at a time and the contact start/end interpolated linearly between steps.
Measured simulate_collision(Scene s, double speed, double max_time) {
  const double R = s.particles.radius, length = 40 * R, gap = 0.01 * R;
  Discs d = testing::discs_of(2, R, s.particles.mass);
  d.x = {10 * R, 12 * R + gap};
  d.y = {5 * R, 5 * R};
  d.vx = {0.5 * speed, -0.5 * speed};
  Engine engine(s, testing::bedless_chute(length), d);
  const double dt = s.integration.dt;
  auto overlap = [&] {
    const Discs& q = engine.discs();
    return 2 * R - std::abs(minimum_image(q.x[1] - q.x[0], length));
  };
  double t_start = -1, previous = overlap();
  while (engine.time() < max_time) {
    engine.advance(1);
    const double now = overlap();
    if (t_start < 0 && now > 0) t_start = engine.time() - dt * now / (now - previous);
    if (t_start >= 0 && now <= 0) {
      const double t_end = engine.time() - dt * now / (now - previous);
      const Discs& q = engine.discs();
      return {t_end - t_start, (q.vx[1] - q.vx[0]) / speed, true};
    }
    previous = now;
  }
  return {0, 0, false};
}

Scene collision_scene(IntegratorKind integrator, double gamma_N, bool clamp, double dt) {
  Scene s = testing::free_box_scene();
  s.contact.gamma_N = gamma_N;
  s.effects.clamp_normal_force = clamp;
  s.effects.friction = FrictionLaw::none;
  s.integration.integrator = integrator;
  s.integration.dt = dt;
  return s;
}

}  // namespace

TEST_CASE("the collision reference reproduces the closed-form Hertz contact time", "[collision]") {
  for (double v : {0.1, 1.0, 10.0}) {
    const auto ref = testing::reference_collision(100.0, 0.0, 0.5, v, false, 10.0, 200000);
    REQUIRE(ref.separated);
    CHECK(ref.contact_time == Approx(testing::hertz_contact_time(100.0, 0.5, v)).epsilon(2e-4));
    CHECK(ref.restitution == Approx(1.0).epsilon(1e-6));
  }
}

namespace {
struct ReferenceRow { double speed, gamma, contact_time, restitution; bool clamp; };

// data/collision_reference.csv, made by scripts/experiments/make_collision_reference.py (pure Python RK4).
std::vector<ReferenceRow> reference_table() {
  std::ifstream in(std::string(CHUTE_SOURCE_DIR) + "/data/collision_reference.csv");
  REQUIRE(in);
  std::vector<ReferenceRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("speed", 0) == 0) continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
    REQUIRE(v.size() == 7);
    rows.push_back({v[0], v[1], v[3], v[4], v[2] != 0});
  }
  REQUIRE(rows.size() == 24);
  return rows;
}
}  // namespace

TEST_CASE("the C++ collision reference agrees with the pure-Python table in data/", "[collision]") {
  for (const ReferenceRow& row : reference_table()) {
    const auto ref = testing::reference_collision(100.0, row.gamma, 0.5, row.speed, row.clamp, 5.0, 400000);
    INFO("v " << row.speed << " gamma " << row.gamma << " clamp " << row.clamp);
    REQUIRE(ref.separated);
    CHECK(ref.contact_time == Approx(row.contact_time).epsilon(1e-8));
    CHECK(ref.restitution == Approx(row.restitution).epsilon(1e-8));
  }
}

TEST_CASE("binary collision: contact time and restitution match the reference table", "[collision]") {
  // dt = t_c / 4000. Gear is fifth order between impacts, but the damping force jumps on at
  // first touch, so every method is low order across a collision: the tolerances below hold
  // for all three at this resolution (measured worst: see docs/model.md).
  for (const ReferenceRow& row : reference_table()) {
    for (IntegratorKind kind : {IntegratorKind::gear_3_16, IntegratorKind::gear_3_20,
                                IntegratorKind::velocity_verlet, IntegratorKind::verlet_exact_damping}) {
      const double dt = row.contact_time / 4000;
      const Measured m = simulate_collision(collision_scene(kind, row.gamma, row.clamp, dt), row.speed, 10.0);
      INFO("clamp " << row.clamp << ", v " << row.speed << ", gamma " << row.gamma << ", "
                    << to_string(kind) << ": reference t_c " << row.contact_time << " e " << row.restitution);
      REQUIRE(m.separated);
      CHECK(m.contact_time == Approx(row.contact_time).epsilon(1e-3));
      CHECK(m.restitution == Approx(row.restitution).epsilon(2e-3));
      CHECK(m.restitution <= 1.0 + 1e-9);  // a collision never creates energy
    }
  }
}

TEST_CASE("with the paper's damping a colliding pair never separates (restitution 0)", "[collision]") {
  // gamma_N M_eff = 500 kg/s: the overlap relaxes as xi' ~ -(k/(gamma M_eff)) xi^{3/2},
  // which reaches zero only as t -> infinity, clamped or not (docs/model.md).
  for (bool clamp : {false, true}) {
    const auto ref = testing::reference_collision(100.0, 1000.0, 0.5, 1.0, clamp, 20.0, 200000);
    CHECK_FALSE(ref.separated);
    for (IntegratorKind kind : {IntegratorKind::velocity_verlet, IntegratorKind::verlet_exact_damping}) {
      const Measured m = simulate_collision(collision_scene(kind, 1000.0, clamp, 1e-4), 1.0, 5.0);
      CHECK_FALSE(m.separated);
    }
  }
}
