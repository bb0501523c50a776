// Observed order of convergence of each integrator on the linear damped oscillator
//   y'' = -w^2 y - 2 z w y'   and the spin decay   omega' = -c omega,
// against their closed-form solutions. Order p is log2(e(dt) / e(dt/2)).

#include <catch2/catch.hpp>
#include <cmath>

#include "kernel/integrators.hpp"
#include "kernel/split_damping.hpp"
#include "support/test_support.hpp"

using namespace chute;

namespace {

struct Oscillator {
  double w = 5.0, z = 0.3, c = 3.0;
  void operator()(Discs& d) const {
    d.fx[0] = 0;
    d.fy[0] = -d.mass[0] * (w * w * d.y[0] + 2 * z * w * d.vy[0]);
    d.torque[0] = -d.inertia[0] * c * d.omega[0];
  }
};

constexpr double kY0 = 1.0, kV0 = 0.3, kW0 = 1.0, kEnd = 2.0;

struct Errors { double y, v, omega; };

// Exact higher derivatives from the ODE itself: y^(k+2) = -w^2 y^(k) - 2 z w y^(k+1).
void seed_exact_history(GearPredictorCorrector<true>& g, const Oscillator& f, double dt) {
  double d[6] = {kY0, kV0};
  for (int k = 2; k < 6; ++k) d[k] = -f.w * f.w * d[k - 2] - 2 * f.z * f.w * d[k - 1];
  g.set_higher_derivatives(0, dt, {0, 0, 0}, {d[3], d[4], d[5]},
                           {f.c * f.c * kW0, -f.c * f.c * f.c * kW0});
}
template <class I> void seed_exact_history(I&, const Oscillator&, double) {}

template <class Integrator>
Errors errors_at_end(Integrator integrator, const Oscillator& f, double dt, bool exact_start) {
  Discs d = testing::discs_of(1, 1.0, 2.0);
  d.y[0] = kY0, d.vy[0] = kV0, d.omega[0] = kW0;
  Oscillator force = f;
  integrator.start(d, force, dt);
  if (exact_start) seed_exact_history(integrator, f, dt);
  const long steps = std::lround(kEnd / dt);
  for (long s = 0; s < steps; ++s) integrator.step(d, force, dt, 1e9);
  const double wd = f.w * std::sqrt(1 - f.z * f.z), decay = std::exp(-f.z * f.w * kEnd);
  const double a = kY0, b = (kV0 + f.z * f.w * kY0) / wd;
  const double y = decay * (a * std::cos(wd * kEnd) + b * std::sin(wd * kEnd));
  const double v = -f.z * f.w * y + decay * wd * (-a * std::sin(wd * kEnd) + b * std::cos(wd * kEnd));
  return {std::abs(d.y[0] - y), std::abs(d.vy[0] - v), std::abs(d.omega[0] - kW0 * std::exp(-f.c * kEnd))};
}

// Orders from dt = 0.01 -> 0.005 -> 0.0025 (errors stay far above round-off there).
template <class Integrator>
Errors observed_order(const Integrator& integrator, const Oscillator& f, bool exact_start = true) {
  const Errors coarse = errors_at_end(integrator, f, 0.005, exact_start);
  const Errors fine = errors_at_end(integrator, f, 0.0025, exact_start);
  INFO("errors at dt = 0.005: " << coarse.y << " " << coarse.v << " " << coarse.omega);
  return {std::log2(coarse.y / fine.y), std::log2(coarse.v / fine.v), std::log2(coarse.omega / fine.omega)};
}

}  // namespace

TEST_CASE("Gear 6/4-value predictor-corrector: order 5 in translation - 4 in rotation", "[integrator]") {
  for (double c0 : {3.0 / 16.0, 3.0 / 20.0}) {
    INFO("first coefficient " << c0);
    const Errors p = observed_order(GearPredictorCorrector<true>(c0), Oscillator{});
    CHECK(p.y == Approx(5.0).margin(0.15));
    CHECK(p.v == Approx(5.0).margin(0.3));
    CHECK(p.omega == Approx(4.0).margin(0.1));
  }
}

TEST_CASE("Gear started with zero higher derivatives drops to order 2", "[integrator]") {
  // The zeros are exact only for constant forces (the paper's free-fall start); on a start
  // inside a contact they leave a one-time O(dt^2) velocity error that never decays.
  const Errors p = observed_order(GearPredictorCorrector<true>(3.0 / 16.0), Oscillator{}, false);
  CHECK(p.y == Approx(2.0).margin(0.1));
  CHECK(p.v == Approx(2.0).margin(0.1));
}

TEST_CASE("velocity Verlet: order 2 for conservative forces - 1 with velocity-dependent damping", "[integrator]") {
  Oscillator undamped;
  undamped.z = 0;
  const Errors conservative = observed_order(VelocityVerlet<true>(), undamped);
  CHECK(conservative.y == Approx(2.0).margin(0.05));
  CHECK(conservative.v == Approx(2.0).margin(0.05));
  // The force sees the half-step velocity v + a dt/2 in place of v(t + dt): O(dt) per force.
  const Errors damped = observed_order(VelocityVerlet<true>(), Oscillator{});
  CHECK(damped.y == Approx(1.0).margin(0.1));
  CHECK(damped.v == Approx(1.0).margin(0.1));
  CHECK(damped.omega == Approx(1.0).margin(0.1));  // torque depends on omega itself
}

namespace {
// The oscillator split as VerletExactDamping expects: spring conservative, damping relaxed
// exactly (v' = -2 z w v over h, omega' = -c omega over h).
struct SplitOscillator {
  Oscillator f;
  void conservative(Discs& d) const {
    d.fx[0] = 0;
    d.fy[0] = -d.mass[0] * f.w * f.w * d.y[0];
  }
  void relax(Discs& d, double h, bool) const {
    d.vy[0] *= std::exp(-2 * f.z * f.w * h);
    d.omega[0] *= std::exp(-f.c * h);
  }
};

Errors split_errors_at_end(const Oscillator& f, double dt) {
  Discs d = testing::discs_of(1, 1.0, 2.0);
  d.y[0] = kY0, d.vy[0] = kV0, d.omega[0] = kW0;
  SplitOscillator force{f};
  VerletExactDamping<true> integrator;
  integrator.start(d, force, dt);
  const long steps = std::lround(kEnd / dt);
  for (long s = 0; s < steps; ++s) integrator.step(d, force, dt, 1e9);
  double y, v;
  if (f.z < 1) {
    const double wd = f.w * std::sqrt(1 - f.z * f.z), decay = std::exp(-f.z * f.w * kEnd);
    const double a = kY0, b = (kV0 + f.z * f.w * kY0) / wd;
    y = decay * (a * std::cos(wd * kEnd) + b * std::sin(wd * kEnd));
    v = -f.z * f.w * y + decay * wd * (-a * std::sin(wd * kEnd) + b * std::cos(wd * kEnd));
  } else {  // overdamped: y = A e^{r1 t} + B e^{r2 t}
    const double root = f.w * std::sqrt(f.z * f.z - 1), r1 = -f.z * f.w + root, r2 = -f.z * f.w - root;
    const double b = (kV0 - r1 * kY0) / (r2 - r1), a = kY0 - b;
    y = a * std::exp(r1 * kEnd) + b * std::exp(r2 * kEnd);
    v = a * r1 * std::exp(r1 * kEnd) + b * r2 * std::exp(r2 * kEnd);
  }
  return {std::abs(d.y[0] - y), std::abs(d.vy[0] - v), std::abs(d.omega[0] - kW0 * std::exp(-f.c * kEnd))};
}
}  // namespace

TEST_CASE("verlet-exact-damping: order 2 (Strang splitting), exact for pure damping", "[integrator]") {
  const Errors coarse = split_errors_at_end(Oscillator{}, 0.005), fine = split_errors_at_end(Oscillator{}, 0.0025);
  CHECK(std::log2(coarse.y / fine.y) == Approx(2.0).margin(0.05));
  CHECK(std::log2(coarse.v / fine.v) == Approx(2.0).margin(0.05));
  CHECK(coarse.omega < 1e-14);  // spin decay alone is solved exactly
  // Stiff, overdamped (rates 0.083 and 300 1/s). Stable for any step, but the splitting drifts
  // the slow creep mode by O(w^2 dt) per unit time: accurate only while 2 z w dt is O(1).
  Oscillator stiff;
  stiff.z = 30;
  for (double dt : {1.0 / 300, 1.0 / 30, 0.05}) {
    const Errors e = split_errors_at_end(stiff, dt);
    INFO("2 z w dt = " << 300 * dt << ": |y - y_exact| = " << e.y << " (y_exact = 0.81)");
    CHECK(std::isfinite(e.y));
    CHECK(e.y < (dt < 0.01 ? 0.02 : 0.6));  // measured 0.012 (1.4%) at 1; 0.42 at 10; 0.57 at 15
  }
}

TEST_CASE("frictionless kernels never touch the angular velocity", "[integrator]") {
  struct SpinPoison {
    void operator()(Discs& d) const {
      d.fx[0] = 1.0;
      d.fy[0] = 0.0;
      d.torque[0] = 1e300;  // would change omega if the integrator read torques
    }
  };
  Discs d = testing::discs_of(1, 1.0, 1.0);
  d.omega[0] = 0.25;
  SpinPoison f;
  GearPredictorCorrector<false> gear(3.0 / 16.0);
  gear.start(d, f, 0.01);
  VelocityVerlet<false> verlet;
  for (int s = 0; s < 10; ++s) gear.step(d, f, 0.01, 1e9), verlet.step(d, f, 0.01, 1e9);
  CHECK(d.omega[0] == 0.25);
  CHECK(d.vx[0] > 0.1);
}

namespace {
// Independent damped springs, one per disc (the Oscillator's law applied to every disc), about
// x = kCentre so that x stays inside the periodic interval.
constexpr double kCentre = 10;
struct Springs {
  Oscillator law;
  void operator()(Discs& d) const {
    for (std::size_t i = 0; i < d.size(); ++i) {
      d.fx[i] = -d.mass[i] * (law.w * law.w * (d.x[i] - kCentre) + 2 * law.z * law.w * d.vx[i]);
      d.fy[i] = -d.mass[i] * (law.w * law.w * d.y[i] + 2 * law.z * law.w * d.vy[i]);
      d.torque[i] = -d.inertia[i] * law.c * d.omega[i];
    }
  }
};
void set_start(Discs& d, std::size_t at, std::size_t k) {  // the k-th distinct start
  const double s = 0.1 * static_cast<double>(k + 1);
  d.x[at] = kCentre + s, d.y[at] = 1 - s, d.vx[at] = -0.5 * s, d.vy[at] = 0.2 + s, d.omega[at] = 2 * s;
}
constexpr std::size_t kSpringDiscs = 13;
constexpr double kSpringDt = 0.01, kNoWrap = 1e9;
// n discs on their springs, disc k at start first + k, under Gear from start().
struct SpringRun {
  Springs f;
  Discs d;
  GearPredictorCorrector<true> gear{3.0 / 16.0};
  explicit SpringRun(std::size_t n, std::size_t first = 0) : d(testing::discs_of(n, 1.0, 2.0)) {
    for (std::size_t k = 0; k < n; ++k) set_start(d, k, first + k);
    gear.start(d, f, kSpringDt);
  }
  void steps(int count) {
    for (int s = 0; s < count; ++s) gear.step(d, f, kSpringDt, kNoWrap);
  }
};
}  // namespace

// Gear's state is interleaved in groups of kLanes discs (discs.hpp): 13 discs fill one group
// and part of the next, so a wrong lane or group would mix two discs' histories.
TEST_CASE("gear-pc: every disc of a 13-disc run follows the same bits as that disc alone", "[integrator]") {
  SpringRun all(kSpringDiscs);
  all.steps(200);
  for (std::size_t k = 0; k < kSpringDiscs; ++k) {
    SpringRun one(1, k);
    one.steps(200);
    INFO("disc " << k);
    CHECK(all.d.x[k] == one.d.x[0]);
    CHECK(all.d.y[k] == one.d.y[0]);
    CHECK(all.d.vx[k] == one.d.vx[0]);
    CHECK(all.d.vy[k] == one.d.vy[0]);
    CHECK(all.d.omega[k] == one.d.omega[0]);
  }
  CHECK(std::abs(all.d.x[12] - kCentre) < 0.1 * 1.3);  // damped: z w t = 3, amplitude e^-3 of the start's
}

TEST_CASE("gear-pc: the state read through its views and set back continues the run bit for bit", "[integrator]") {
  SpringRun run(kSpringDiscs);
  // Right after start() the first scaled derivative is dt v, disc by disc.
  const std::vector<NamedArray> at_start = run.gear.state_views();
  REQUIRE(at_start.size() == 13);
  REQUIRE(at_start[0].name == "gear_x1");
  REQUIRE(at_start[5].name == "gear_y1");
  for (std::size_t i = 0; i < kSpringDiscs; ++i) {
    double x1 = 0, y1 = 0;
    at_start[0].copy_out(i, 1, &x1);
    at_start[5].copy_out(i, 1, &y1);
    CHECK(x1 == kSpringDt * run.d.vx[i]);
    CHECK(y1 == kSpringDt * run.d.vy[i]);
  }
  run.steps(50);
  // A copy of the state into owned arrays, as a checkpoint read back gives them.
  std::vector<NamedArray> saved;
  for (const NamedArray& view : run.gear.state_views()) {
    NamedArray a;
    a.name = view.name;
    a.values.resize(view.size());
    view.copy_out(0, view.size(), a.values.data());
    saved.push_back(std::move(a));
  }
  SpringRun resumed(kSpringDiscs, 3);  // another start and history, both replaced
  resumed.d = run.d;
  resumed.gear.set_state(saved);
  run.steps(50), resumed.steps(50);
  for (std::size_t i = 0; i < kSpringDiscs; ++i) {
    INFO("disc " << i);
    CHECK(resumed.d.x[i] == run.d.x[i]);
    CHECK(resumed.d.vy[i] == run.d.vy[i]);
    CHECK(resumed.d.omega[i] == run.d.omega[i]);
  }
  std::vector<NamedArray> short_one = saved;
  short_one[3].values.pop_back();
  CHECK_THROWS_AS(resumed.gear.set_state(short_one), std::invalid_argument);
}
