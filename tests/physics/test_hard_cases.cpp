// Hard cases that must stay physical, each with the reason it is hard. Every assertion is a
// physical bound (no tunnelling, energy never gained, momentum kept), not just "no crash".

#include <catch2/catch.hpp>
#include <cmath>

#include "run/engine.hpp"
#include "support/test_support.hpp"

using namespace chute;

namespace {

// Mechanical energy T + T_r + E_el + U: with only dissipative forces besides gravity and the
// springs it can only fall. Returns the largest rise between samples, relative to its scale.
struct EnergyWatch {
  double start = NAN, previous = NAN, worst_rise = 0, lowest_y = INFINITY;
  void sample(Engine& e) {
    const EnergySample s = e.energy();
    const double mech = s.kinetic_translational + s.kinetic_rotational + s.elastic + s.potential_gravity;
    if (std::isnan(start)) start = mech;
    if (!std::isnan(previous)) worst_rise = std::max(worst_rise, mech - previous);
    previous = mech;
    for (double y : e.discs().y) lowest_y = std::min(lowest_y, y);
  }
};

// Runs `seconds` of simulated time, sampling the energy `samples` times; no guard may trip.
EnergyWatch run_watched(Engine& engine, double seconds, double dt, long samples) {
  EnergyWatch watch;
  const long steps = std::lround(seconds / dt), every = std::max(1L, steps / samples);
  for (long k = 0; k < steps; k += every) {
    engine.advance(every);
    REQUIRE_FALSE(engine.trip().tripped());
    watch.sample(engine);
  }
  return watch;
}

Scene bed_scene(BedType bed, IntegratorKind kind, double dt) {
  Scene s;
  s.bed.type = bed;
  s.chute.length_R = 25;
  s.integration.integrator = kind;
  s.integration.dt = dt;
  return s;
}

}  // namespace

TEST_CASE("hard case: a 30 m/s impact into the smooth bed neither tunnels nor gains energy", "[hard]") {
  // Why hard: at 30 m/s (the speeds a 30-degree chute reaches) the overlap builds up over a few
  // hundred steps only, and a disc that gets past the bed discs' equator never comes back.
  for (auto [kind, dt] : {std::pair{IntegratorKind::gear_3_16, 5e-5}, std::pair{IntegratorKind::verlet_exact_damping, 1e-3},
                          std::pair{IntegratorKind::velocity_verlet, 2e-4}}) {
    Scene s = bed_scene(BedType::smooth, kind, dt);
    Discs d = testing::discs_of(1, 10.0, 1.0);
    d.x = {123.4};  // between two bed discs' tops: the deepest point of the bed
    d.y = {6.6 + 10.0 + 0.5};
    d.vy = {-30.0};
    Engine engine(s, build_chute(s), d);
    const EnergyWatch watch = run_watched(engine, 2.0, dt, 400);
    INFO(to_string(kind) << ": lowest centre " << watch.lowest_y << " m, worst energy rise " << watch.worst_rise << " J");
    CHECK(watch.lowest_y > 6.6);           // the centre stays above the bed discs' tops
    CHECK(watch.worst_rise < 1e-6 * 450);  // 450 J came in: round-off at most
    CHECK(engine.max_overlap_ratio() < 1.0);
  }
}

TEST_CASE("hard case: grazing frictional impacts and sliding-to-rolling never gain energy", "[hard]") {
  // Why hard: a tangential model that lets the slip overshoot (a sign or cap error, or an
  // explicit step too large for gamma_S) pumps energy into spin; the classic bug.
  for (auto [kind, dt] : {std::pair{IntegratorKind::gear_3_16, 5e-5}, std::pair{IntegratorKind::verlet_exact_damping, 1e-3},
                          std::pair{IntegratorKind::velocity_verlet, 1e-4}}) {
    for (double spin : {-3.0, 0.0, 3.0}) {
      Scene s = bed_scene(BedType::flat, kind, dt);
      s.chute.angle_deg = 0;
      Discs d = testing::discs_of(1, 10.0, 1.0);
      d.x = {50.0};
      d.y = {10.2};
      d.vx = {8.0};     // grazing: 8 m/s along the wall, 0.5 m/s into it
      d.vy = {-0.5};
      d.omega = {spin};  // backspin, none, topspin
      Engine engine(s, build_chute(s), d);
      const EnergyWatch watch = run_watched(engine, 3.0, dt, 600);
      const Discs& q = engine.discs();
      INFO(to_string(kind) << " spin " << spin << ": worst rise " << watch.worst_rise << " J");
      CHECK(watch.worst_rise < 1e-9 * 100);
      CHECK(watch.previous < watch.start);  // friction took energy
      // By the end it rolls: the contact point is (nearly) at rest, v_x = -l omega.
      const double lever = 10.0 - (10.0 - q.y[0]) / 2;
      CHECK(std::abs(q.vx[0] + lever * q.omega[0]) < 0.02 * std::abs(q.vx[0]));
    }
  }
}

TEST_CASE("hard case: mixed radii up to 3 collide with momentum kept and no missed contact", "[hard]") {
  // Why hard: the cell size follows the largest disc, so small discs share cells with many
  // others, and a large disc's contacts reach into neighbouring cells from any side.
  Scene s = testing::free_box_scene(2000.0, 10.0);
  s.contact.gamma_N = 5.0;
  s.integration.integrator = IntegratorKind::verlet_exact_damping;
  s.integration.dt = 1e-3;
  Discs d = testing::discs_of(3, 10.0, 1.0);
  d.radius = {30.0, 10.0, 10.0};
  d.mass = {9.0, 1.0, 1.0};  // same density
  for (std::size_t i = 0; i < 3; ++i) d.inertia[i] = 0.5 * d.mass[i] * d.radius[i] * d.radius[i];
  d.x = {1000.0, 1050.0, 960.0};
  d.y = {500.0, 505.0, 470.0};
  d.vx = {0.0, -3.0, 2.0};
  d.vy = {0.0, 0.0, 1.5};
  Engine engine(s, testing::bedless_chute(2000.0), d);
  auto momentum = [&] {
    double px = 0, py = 0;
    for (std::size_t i = 0; i < 3; ++i) px += engine.discs().mass[i] * engine.discs().vx[i], py += engine.discs().mass[i] * engine.discs().vy[i];
    return std::pair{px, py};
  };
  const auto before = momentum();
  double deepest = 0;
  for (int k = 0; k < 4000; ++k) {
    engine.advance(1);
    deepest = std::max(deepest, engine.max_overlap_ratio());
  }
  const auto after = momentum();
  CHECK(deepest > 0.01);     // both small discs hit the large one
  CHECK(deepest < 0.5);      // and were stopped well before passing through
  CHECK(after.first == Approx(before.first).margin(1e-12));
  CHECK(after.second == Approx(before.second).margin(1e-12));
  CHECK(std::abs(engine.discs().vx[0]) > 1e-3);  // the large disc was pushed
}
