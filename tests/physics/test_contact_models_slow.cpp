// The tangential spring's history where a run's bookkeeping could lose it: a contact that
// crosses the periodic seam while the neighbour list is rebuilt under it, and a run with
// sliding springs and rolling resistance stopped and resumed from its checkpoint
// (`chute-sim run --resume`). Catch tag [slow] (ctest label slow, tests/CMakeLists.txt).

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "core/contact_law.hpp"
#include "io/run_reader.hpp"
#include "run/engine.hpp"
#include "run/run_driver.hpp"
#include "scene/scene_loader.hpp"
#include "support/shell_support.hpp"
#include "support/run_series.hpp"
#include "support/test_support.hpp"

using namespace chute;
using chute::testing::require_identical_series;
namespace fs = std::filesystem;

namespace {

std::string num(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

// Two discs (R = 1 m, M = 1 kg) collide obliquely: approach speed u = 1 m/s along x, tangential
// relative speed 0.3 m/s, linear law with e = 0.8 and t_c = 1 ms, Cundall-Strack spring k_T =
// 2/7 k_N, mu = 0.3. The slip mode's period (2.2 ms) is longer than the contact, so the spring
// is loaded, partly unloads and the outcome (spins, tangential rebound) depends on its history.
// The pair drifts along x at U = 4000 m/s: it moves 4 R during the contact, and the neighbour
// list (skin 0.1 R) is rebuilt about 40 times under it. `centre_at_middle` is the pair's centre
// at the middle of the contact.
struct Oblique {
  std::vector<double> rel_vx, rel_vy, omega_a, omega_b, rel_x;  // sampled through the contact
  double stretch_mid = 0;                                      // the spring at mid-contact
  double xa_mid = 0, xb_mid = 0;                               // wrapped x at mid-contact
  long builds = 0;
};

Oblique oblique_collision(double centre_at_middle) {
  const LoadedScene loaded = load_scene_text(
      "chute: {angle_deg: 0, length_R: 40, gravity: 0}\n"
      "bed: {type: none}\n"
      "particles: {radius: 1.0, mass: 1.0}\n"
      "contact: {normal_law: linear, restitution: 0.8, contact_time: 1.0e-3, k_T: " +
          num(2.0 / 7 * 0.5 * (M_PI * M_PI + std::log(0.8) * std::log(0.8)) / 1e-6) + ", mu: 0.3}\n"
      "effects: {normal_damping: true, friction: cundall_strack}\n"
      "integration: {integrator: velocity-verlet, dt: 5.0e-7, steps: 1}\n",
      "seam.yaml");
  const Scene& s = loaded.scene;
  const double R = 1.0, L = 40.0, dt = s.integration.dt, u = 1.0, ut = 0.3, U = 4000.0, t_c = 1e-3;
  const long touch = 5;
  const double gap = touch * dt * u;
  const double centre0 = centre_at_middle - U * (touch * dt + 0.5 * t_c);
  Discs d = testing::discs_of(2, R, 1.0);
  d.x = {centre0 - R - 0.5 * gap, centre0 + R + 0.5 * gap};
  for (double& x : d.x) x -= L * std::floor(x / L);
  d.y = {5 * R, 5 * R};
  d.vx = {U + 0.5 * u, U - 0.5 * u};
  d.vy = {0.5 * ut, -0.5 * ut};
  Engine engine(s, testing::bedless_chute(L), d);
  Oblique o;
  const long total = touch + std::lround(1.3 * t_c / dt), every = 20;
  const long builds0 = engine.neighbour_builds();
  for (long k = 0; k < total; k += every) {
    engine.advance(every);
    const Discs& q = engine.discs();
    o.rel_vx.push_back(q.vx[1] - q.vx[0]), o.rel_vy.push_back(q.vy[1] - q.vy[0]);
    o.omega_a.push_back(q.omega[0]), o.omega_b.push_back(q.omega[1]);
    o.rel_x.push_back(minimum_image(q.x[1] - q.x[0], L));
    if (o.xa_mid == 0 && engine.step() >= touch + std::lround(0.5 * t_c / dt)) {
      const std::vector<double> h = engine.state_views().contact_history;
      o.stretch_mid = h.size() == 3 ? h[2] : 0.0;
      o.xa_mid = q.x[0], o.xb_mid = q.x[1];
    }
  }
  REQUIRE_FALSE(engine.trip().tripped());
  o.builds = engine.neighbour_builds() - builds0;
  return o;
}

double worst_relative(const std::vector<double>& a, const std::vector<double>& b, double scale) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (std::size_t k = 0; k < a.size(); ++k) worst = std::max(worst, std::abs(a[k] - b[k]) / scale);
  return worst;
}

}  // namespace

TEST_CASE("seam: a tangential spring crossing the periodic boundary gives the trajectory it gives away from it",
          "[slow][laws][seam]") {
  // The same collision centred on the seam x = 0 = L and at L/2. The two runs differ only in
  // the absolute x the arithmetic sees: positions near 40 m and near 20 m round differently
  // (an ulp of 7e-15 m against 3.5e-15 m each step), which reaches the overlap (at most 3e-4 m)
  // as a random walk of about sqrt(2000) ulp: 1e-9 relative. A spring reset at the seam or at
  // a rebuild would change the spins by O(1) (they come from the spring alone). Asserted: every
  // sampled relative velocity, spin and separation agree within 1e-7 of its scale.
  const Oblique seam = oblique_collision(0.0), away = oblique_collision(20.0);
  INFO("mid-contact: x " << seam.xa_mid << " and " << seam.xb_mid << ", stretch " << seam.stretch_mid << " (away "
                         << away.stretch_mid << "); rebuilds " << seam.builds << " and " << away.builds);
  // Not vacuous: the pair straddles the seam at mid-contact, the spring is loaded there, and
  // the list was rebuilt under the contact many times.
  CHECK(seam.xa_mid > 30.0);
  CHECK(seam.xb_mid < 10.0);
  CHECK(std::abs(seam.stretch_mid) > 1e-6);
  CHECK(seam.builds > 20);
  CHECK(std::abs(seam.omega_a.back()) > 0.01);  // the spring spun the discs
  const double spin_scale = std::abs(seam.omega_a.back());
  const double dv = worst_relative(seam.rel_vx, away.rel_vx, 1.0), dvt = worst_relative(seam.rel_vy, away.rel_vy, 0.3);
  const double dwa = worst_relative(seam.omega_a, away.omega_a, spin_scale);
  const double dwb = worst_relative(seam.omega_b, away.omega_b, spin_scale);
  const double dx = worst_relative(seam.rel_x, away.rel_x, 1e-3);
  INFO("worst relative differences: v_x " << dv << ", v_y " << dvt << ", omega " << dwa << ", " << dwb << ", x " << dx);
  CHECK(dv < 1e-7);
  CHECK(dvt < 1e-7);
  CHECK(dwa < 1e-7);
  CHECK(dwb < 1e-7);
  CHECK(dx < 1e-7);
  CHECK(seam.stretch_mid == Approx(away.stretch_mid).epsilon(1e-7));
  if (std::getenv("CHUTE_LAWS_REPORT"))
    std::printf("seam: worst relative differences v_x %.2e v_y %.2e omega %.2e %.2e x %.2e; stretch %.3e; rebuilds %ld\n",
                dv, dvt, dwa, dwb, dx, seam.stretch_mid, seam.builds);
}

namespace {

// 40 discs dropped on a rough bed at 22 degrees, Hertz-Tsuji contacts (e = 0.5), Cundall-Strack
// springs without dashpot (a sliding spring then sits exactly at mu |F_N|), constant-torque
// rolling resistance. Two seconds in `steps` steps; 100 energy samples, 20 frames, 5 flushes.
std::string spring_scene(const std::string& integrator, double dt, long steps) {
  return "chute: {angle_deg: 22, length_R: 15}\n"
         "bed: {type: rough}\n"
         "particles: {count: 40}\n"
         "initial: {first_row_height_R: 1.8, disturbance_R: 0.05}\n"
         "contact: {normal_law: hertz_tsuji, restitution: 0.5, k_N: 100, k_T: 50, gamma_T: 0, mu: 0.3, mu_R: 0.05}\n"
         "effects: {normal_damping: true, friction: cundall_strack, rolling_resistance: constant_torque, gravity: true}\n"
         "integration: {integrator: " + integrator + ", dt: " + num(dt) + ", steps: " + std::to_string(steps) + "}\n"
         "output: {energy_interval: " + std::to_string(steps / 100) + ", trajectory_interval: " +
         std::to_string(steps / 20) + ", flush_interval: " + std::to_string(steps / 5) + "}\n";
}

// How many springs of the engine's state sit at the Coulomb limit (sliding) and how many are
// loaded at all. F_N is recomputed from the state as velocity Verlet's last force evaluation saw
// it: positions as they are, velocities half a kick back (v - dt/2 f/m).
struct SpringCount {
  long loaded = 0, sliding = 0;
};
SpringCount count_springs(const Engine& engine, const Scene& s) {
  const Discs& d = engine.discs();
  const BedDiscs& bed = engine.chute().bed;
  const double L = engine.chute().length, dt = engine.dt();
  const TsujiHertzNormal normal{s.contact.k_N, s.contact.alpha, false};
  const std::vector<double> h = engine.state_views().contact_history;
  SpringCount c;
  const std::size_t n = d.size();
  auto half_v = [&](std::size_t i, double& vx, double& vy) {
    vx = d.vx[i] - 0.5 * dt * d.fx[i] / d.mass[i];
    vy = d.vy[i] - 0.5 * dt * d.fy[i] / d.mass[i];
  };
  for (std::size_t k = 0; k + 2 < h.size(); k += 3) {
    const auto i = static_cast<std::size_t>(h[k]);
    const double partner = h[k + 1], stretch = h[k + 2];
    if (stretch == 0 || partner < 0) continue;
    const auto j = static_cast<std::size_t>(partner);
    double xj, yj, rj, vxj = 0, vyj = 0;
    if (j < n) {
      xj = d.x[j], yj = d.y[j], rj = d.radius[j];
      half_v(j, vxj, vyj);
    } else {
      xj = bed.x[j - n], yj = bed.y[j - n], rj = bed.radius[j - n];
    }
    const double dx = minimum_image(d.x[i] - xj, L), dy = d.y[i] - yj, dist = std::hypot(dx, dy);
    const double overlap = d.radius[i] + rj - dist;
    if (overlap <= 0) continue;
    double vxi, vyi;
    half_v(i, vxi, vyi);
    const double rate = -((vxi - vxj) * dx + (vyi - vyj) * dy) / dist;
    const double fn = normal.force(0.5 * d.mass[i], overlap, rate);  // M_eff = M/2: bed same_as_flow
    ++c.loaded;
    if (std::abs(s.contact.k_T * stretch) > (1 - 1e-6) * s.contact.mu * std::abs(fn)) ++c.sliding;
  }
  return c;
}

}  // namespace

TEST_CASE("resume: sliding springs and rolling resistance continue bit for bit from a checkpoint",
          "[slow][laws][resume]") {
  const fs::path dir = chute::testing::fresh_test_dir("contact-models", "resume");
  for (auto [integrator, dt] : {std::pair{"velocity-verlet", 2e-4}, std::pair{"gear-3/16", 5e-5}}) {
    const long steps = std::lround(2.0 / dt);
    const std::string yaml = spring_scene(integrator, dt, steps);
    const fs::path scene = dir / "scene.yaml";
    {
      std::ofstream out(scene);
      out << yaml;
    }
    const LoadedScene loaded = load_scene_file(scene.string());
    // Stopped between flushes (the stop's own checkpoint) and right at a flush (the flush's).
    for (long stop : {steps * 71 / 100 + 3, 3 * (steps / 5)}) {
      INFO(integrator << ", stopped at step " << stop);
      const fs::path full = dir / "full.h5", cut = dir / "cut.h5";
      fs::remove(full), fs::remove(cut);
      const auto uninterrupted =
          chute::testing::shell(std::string(CHUTE_BINARY) + " run -q " + scene.string() + " -o " + full.string());
      INFO(uninterrupted.output);
      REQUIRE(uninterrupted.code == 0);
      RunOptions options;
      options.output_path = cut.string();
      options.stop_at_step = stop;
      const RunSummary stopped = run_scene(loaded, options);
      REQUIRE(stopped.status == RunStatus::interrupted);
      REQUIRE(stopped.steps_done < steps);
      // Not vacuous: at the step the run stopped, springs are loaded and some slide. The same
      // engine stepped in-process to that step (a run is deterministic) shows them.
      Engine engine = make_engine(loaded.scene);
      engine.advance(stopped.steps_done);
      REQUIRE(engine.has_contact_history());
      const SpringCount springs = count_springs(engine, loaded.scene);
      INFO("springs loaded " << springs.loaded << ", at the Coulomb limit " << springs.sliding);
      CHECK(springs.loaded > 5);
      if (std::string(integrator) == "velocity-verlet") CHECK(springs.sliding > 0);  // F_N recomputable for Verlet
      const auto resumed = chute::testing::shell(std::string(CHUTE_BINARY) + " run -q --resume " + cut.string());
      INFO(resumed.output);
      REQUIRE(resumed.code == 0);
      require_identical_series(full, cut);
      if (std::getenv("CHUTE_LAWS_REPORT"))
        std::printf("resume %s stop %ld (steps_done %ld): springs loaded %ld, sliding %ld\n", integrator, stop,
                    stopped.steps_done, springs.loaded, springs.sliding);
    }
  }
}
