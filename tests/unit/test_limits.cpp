// What a chute can hold, and what a run may cost: a pile too deep for its own weight is rejected
// before any work (saying how many discs fit), so are discs that start inside each other; memory
// does not grow with how high a disc flies, all discs in one cell work, and the output file
// grows only with what the scene asks to record.

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/contact_law.hpp"
#include "setup/derived.hpp"
#include "setup/pile.hpp"
#include "run/engine.hpp"
#include "core/errors.hpp"
#include "setup/initial_state.hpp"
#include "scene/scene_loader.hpp"
#include "support/shell_support.hpp"
#include "support/test_support.hpp"

using namespace chute;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("limits", name); }

// The SceneError a scene's initial state raises, or "" when it builds.
std::pair<std::string, std::string> initial_error(const Scene& s) {
  try {
    initial_discs(s, build_chute(s).length);
  } catch (const SceneError& e) {
    return {e.key(), e.what()};
  }
  return {};
}

}  // namespace

TEST_CASE("limits: a pile too deep for its own weight is rejected naming particles.count and how many fit", "[limits]") {
  // Why: discs are soft (Hertz); a settled column of n rows presses its bottom contacts with
  // n M g_n / sqrt(3), so beyond some depth they sit inside each other deeper than the overlap
  // guard allows. Such a start cannot be placed without that overlap.
  Scene s;
  s.chute.length_R = 25;
  s.integration.steps = 10;
  const double L = build_chute(s).length;
  const double fit = discs_within_weight_overlap(s.guards.max_overlap, L, s);
  INFO("fit = " << fit);
  REQUIRE(fit > 1000);
  // The bound is the weight overlap formula solved for the count: at `fit` discs it is exactly the limit.
  CHECK(weight_overlap_ratio(fit, L, s) == Approx(s.guards.max_overlap).epsilon(1e-12));
  s.particles.count = static_cast<long>(std::floor(fit));
  CHECK(initial_error(s).first.empty());
  s.particles.count += 1;
  const auto [key, message] = initial_error(s);
  CHECK(key == "particles.count");
  CHECK(message.find("at most " + std::to_string(static_cast<long>(std::floor(fit))) + " discs fit") != std::string::npos);
  // Stiffer contacts hold a deeper pile (fit ~ k_N), so the same count then fits.
  s.contact.k_N *= 2;
  CHECK(initial_error(s).first.empty());
  // No pile without a normal gravity component: a free box takes any count.
  Scene box = s;
  box.chute.gravity = 0;
  box.particles.count = 100000;
  CHECK(std::isinf(discs_within_weight_overlap(1.0, L, box)));
  // The command line: exit 2 before any output exists, at once even for 10^8 discs.
  const fs::path dir = fresh_dir("pile");
  const auto r = chute::testing::shell(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                                       "/configs/quick-smooth-20.yaml -q --set particles.count=100000000 -o " +
                                       (dir / "x.h5").string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(r.output.find("particles.count = 100000000: too many discs for the chute") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "x.h5"));
}

TEST_CASE("limits: discs of a start file that overlap beyond the guard or share a centre are named", "[limits]") {
  const fs::path dir = fresh_dir("file");
  Scene s;
  s.bed.type = BedType::flat;
  s.initial.kind = InitialKind::file;
  s.integration.steps = 10;
  auto with_rows = [&](const std::string& rows) {
    s.initial.file = (dir / "discs.csv").string();
    std::ofstream(s.initial.file) << "x,y,radius\n" << rows;
    return initial_error(s);
  };
  // Touching and slightly overlapping (a settled packing from an earlier run) is fine.
  CHECK(with_rows("100,20,10\n119,20,10\n300,20,10\n").first.empty());
  // Discs 1 and 2 overlap by 1.5 R (the guard allows 1 R).
  auto [key, message] = with_rows("100,20,10\n300,20,10\n305,20,10\n");
  CHECK(key == "initial.file");
  CHECK(message.find("discs 1 and 2 overlap by 1.5 of the smaller radius") != std::string::npos);
  // Across the periodic edge too (L = 500 m here).
  std::tie(key, message) = with_rows("2,20,10\n250,20,10\n497,20,10\n");
  CHECK(message.find("discs 0 and 2 overlap") != std::string::npos);
  // Same centre: no contact direction, no force; rejected whatever the guard.
  s.guards.max_overlap = 10;
  std::tie(key, message) = with_rows("100,20,10\n250,20,10\n100,20,10\n");
  CHECK(message.find("discs 0 and 2 have the same centre") != std::string::npos);
}

TEST_CASE("limits: a disc flying 1e6 R high costs one cell - not a grid - and flies ballistically", "[limits]") {
  Scene s;
  s.particles.count = 60;
  s.chute.length_R = 25;
  s.integration.integrator = IntegratorKind::verlet_exact_damping;
  s.integration.dt = 1e-3;
  const Chute chute = build_chute(s);
  Discs d = initial_discs(s, chute.length);
  d.y[0] = 1e7;   // 1e6 R above the bed
  d.vy[0] = 500;  // and climbing: 0.05 R per step
  Engine engine(s, chute, d);
  const std::size_t entities = d.size() + chute.bed.size();
  std::size_t most_cells = 0;
  for (int k = 0; k < 20; ++k) {
    engine.advance(100);
    REQUIRE_FALSE(engine.trip().tripped());
    most_cells = std::max(most_cells, engine.occupied_cells());
  }
  // Sorted occupied cells only: at most one per disc, whatever the spread of heights.
  CHECK(most_cells <= entities);
  const double t = engine.time(), g_n = 9.81 * std::cos(20 * M_PI / 180);
  // Alone up there it flies on the parabola (Verlet is exact for constant forces, up to round-off).
  CHECK(engine.discs().vy[0] == Approx(500 - g_n * t).epsilon(1e-12));
  CHECK(engine.discs().y[0] == Approx(1e7 + 500 * t - 0.5 * g_n * t * t).epsilon(1e-12));
}

TEST_CASE("limits: all discs in one cell push apart with momentum kept", "[limits]") {
  // Why hard: every pair is a candidate (the quadratic worst case of a cell list), and the
  // overlaps start far beyond the physical range, so only the contact law's own limits hold.
  Scene s = testing::free_box_scene(400.0, 10.0);
  s.integration.integrator = IntegratorKind::verlet_exact_damping;
  s.integration.dt = 1e-4;
  s.contact.gamma_N = 5;  // weak damping: the packing springs apart instead of creeping
  std::mt19937_64 rng(3);
  // The neighbour search uses cells of 2 R + skin = 22 m: [200, 220) x [506, 526) lies in one.
  std::uniform_real_distribution<double> u(0.0, 20.0);
  Discs d = testing::discs_of(30, 10.0, 1.0);
  for (std::size_t i = 0; i < d.size(); ++i) d.x[i] = 200 + u(rng), d.y[i] = 506 + u(rng);
  Engine engine(s, testing::bedless_chute(400.0), d);
  engine.guard_limits().max_overlap = INFINITY;  // they start inside each other on purpose
  CHECK(engine.occupied_cells() == 1);
  CHECK(engine.max_overlap_ratio() > 1.0);
  engine.advance(30000);
  REQUIRE_FALSE(engine.trip().tripped());
  REQUIRE(engine.state_is_finite());
  double px = 0, py = 0, scale = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    px += engine.discs().mass[i] * engine.discs().vx[i];
    py += engine.discs().mass[i] * engine.discs().vy[i];
    scale += engine.discs().mass[i] * std::hypot(engine.discs().vx[i], engine.discs().vy[i]);
  }
  CHECK(scale > 1.0);  // they were pushed apart hard
  CHECK(std::abs(px) < 1e-12 * scale);
  CHECK(std::abs(py) < 1e-12 * scale);
  CHECK(engine.occupied_cells() > 1);       // spread over cells now
  CHECK(engine.max_overlap_ratio() < 0.5);  // and (nearly) apart
}

TEST_CASE("limits: without energy samples and frames the file size does not grow with the steps", "[limits]") {
  // A checkpoint per flush overwrites its slot in place: 10 or 100 flushes cost the same bytes.
  const fs::path dir = fresh_dir("size");
  auto size_after = [&](long steps) {
    const fs::path out = dir / ("run" + std::to_string(steps) + ".h5");
    const auto r = chute::testing::shell(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                                         "/configs/quick-smooth-20.yaml -q --set integration.integrator=verlet-exact-damping "
                                         "--set integration.dt=0.001 --set integration.end_time=" +
                                         std::to_string(static_cast<double>(steps) / 1000.0) +
                                         " --set output.energy_interval=0 --set output.trajectory_interval=0 "
                                         "--set output.flush_interval=100 -o " + out.string());
    INFO(r.output);
    REQUIRE(r.code == 0);
    return fs::file_size(out);
  };
  const auto small = size_after(1000), large = size_after(10000);
  INFO(small << " bytes after 1000 steps, " << large << " after 10000");
  CHECK(large == small);
}
