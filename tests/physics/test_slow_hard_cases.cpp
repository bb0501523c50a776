// The long hard cases (ctest label `slow`, Catch tag [slow], hidden from a plain run; minutes
// each). Every case says why it is hard and asserts a physical bound; each prints its measured
// margins on a "margin:" line (recorded in docs/reports/robustness.md). Run them with
//   ctest --test-dir build -L slow --output-on-failure     or     bash scripts/test.sh --slow

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <set>

#include "kernel/cell_list.hpp"
#include "run/engine.hpp"
#include "core/errors.hpp"
#include "io/disc_reader.hpp"
#include "io/run_reader.hpp"
#include "io/run_writer.hpp"
#include "setup/initial_state.hpp"
#include "scene/scene_loader.hpp"
#include "support/shell_support.hpp"
#include "support/test_support.hpp"

using namespace chute;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("slow", name); }

LoadedScene paper_scene(const std::string& config, const std::vector<std::string>& overrides) {
  return load_scene_file(std::string(CHUTE_SOURCE_DIR) + "/configs/" + config, overrides);
}

// The energy-balance residual as the run's guard measures it: |E(t) - E(0)| against the energy
// in play (dissipated + kinetic + elastic), sampled every `every` steps.
struct ResidualWatch {
  double initial_total = NAN;
  std::vector<double> residual;  // one per sample
  void sample(Engine& e) {
    const EnergySample s = e.energy();
    if (std::isnan(initial_total)) initial_total = s.total();
    const double in_play = s.dissipated_normal + s.dissipated_tangential + s.kinetic_translational +
                           s.kinetic_rotational + s.elastic;
    residual.push_back(in_play > 0 ? std::abs(s.total() - initial_total) / in_play : 0);
  }
  double max_between(std::size_t a, std::size_t b) const {
    double m = 0;
    for (std::size_t k = a; k < b && k < residual.size(); ++k) m = std::max(m, residual[k]);
    return m;
  }
};

// Runs `steps` steps in chunks of `every`, sampling the residual and the largest overlap seen.
// No guard may trip.
ResidualWatch run_watched(Engine& engine, long steps, long every, double* deepest = nullptr) {
  ResidualWatch watch;
  watch.sample(engine);
  for (long done = 0; done < steps; done += every) {
    engine.advance(std::min(every, steps - done));
    INFO("step " << engine.step() << ": " << chute::name_of(engine.trip().guard));
    REQUIRE_FALSE(engine.trip().tripped());
    watch.sample(engine);
    if (deepest) *deepest = std::max(*deepest, engine.max_overlap_ratio());
  }
  return watch;
}

bool all_finite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

TEST_CASE("slow: the 10 degree steady state over a million steps keeps its energy balance", "[slow][.]") {
  // Why hard: 10^6 steps of a dense, slowly creeping packing accumulate every bias of the
  // integrator and of the dissipation ledger; Gear at 5e-5 s lets the residual grow to 4.6 %
  // (docs/model.md). The split method at the paper's own dt must hold it flat.
  const LoadedScene loaded = paper_scene("paper-steady-10.yaml", {"integration.integrator=verlet-exact-damping",
                                                                  "integration.dt=0.001", "integration.steps=1000000"});
  Engine engine = make_engine(loaded.scene);
  const ResidualWatch watch = run_watched(engine, 1'000'000, 1000);
  const std::size_t half = watch.residual.size() / 2;
  const double first = watch.max_between(1, half), second = watch.max_between(half, watch.residual.size());
  std::printf("margin: 10deg XD 1e-3 1e6 steps: residual max first half %.3g, second half %.3g\n", first, second);
  CHECK(second < 1e-4);           // bounded: far below the 10 % guard
  CHECK(second < 2 * first + 1e-7);  // and not growing
}

TEST_CASE("slow: a dense column of 1000 discs settles on the rough bed - kinetic energy and creep die out", "[slow][.]") {
  // Why hard: 42 close-packed rows press the bottom discs into the rough bed's gaps; at rest the
  // forces must balance, and any bias (a tangential force that does not vanish at zero slip,
  // an asymmetric sweep) shows as kinetic energy that stops decaying or a steady creep. Started
  // hexagonally packed with 1 % gaps, so the column lands gently (a square lattice of 2000 or
  // 3000 discs collapses from its own height and trips the overlap or tunnelling guard: the
  // physics of dropping a tall column, docs/reports/robustness.md).
  const fs::path dir = fresh_dir("column");
  const fs::path csv = dir / "hex.csv";
  const double R = 10.0, L = 500.0;  // paper-rough-20's chute: L0 = 50 R, fitted to >= 500 m
  {
    std::ofstream out(csv);
    out << "x,y\n";
    const int columns = static_cast<int>(L / (2.02 * R));
    const double px = L / columns, py = px * std::sqrt(3.0) / 2;
    for (int i = 0; i < 1000; ++i) {
      const int row = i / columns, col = i % columns;
      out << (col + 0.5 + 0.5 * (row % 2)) * px << "," << 1.75 * R + row * py << "\n";
    }
  }
  const LoadedScene loaded = paper_scene("paper-rough-20.yaml", {"chute.angle_deg=0", "initial.kind=file",
                                                                 "initial.file=" + csv.string(),
                                                                 "integration.integrator=verlet-exact-damping",
                                                                 "integration.dt=0.01", "integration.steps=1"});
  Engine engine = make_engine(loaded.scene);
  const std::size_t n = engine.discs().size();
  auto kinetic = [&] {
    const EnergySample e = engine.energy();
    return e.kinetic_translational + e.kinetic_rotational;
  };
  auto mean_x = [&] {
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += testing::unwrapped_x(engine.discs(), i, engine.chute().length);
    return sum / static_cast<double>(n);
  };
  const double scale = static_cast<double>(n) * 9.81 * R;  // the column's weight over one radius
  double deepest = 0, ke_peak = 0;
  std::vector<double> ke, x;  // every 10 s
  for (int k = 0; k < 30; ++k) {  // 300 s
    engine.advance(1000);
    REQUIRE_FALSE(engine.trip().tripped());
    deepest = std::max(deepest, engine.max_overlap_ratio());
    ke.push_back(kinetic() / scale);
    x.push_back(mean_x() / R);
    ke_peak = std::max(ke_peak, ke.back());
  }
  const double creep_late = std::abs(x[29] - x[24]), creep_early = std::abs(x[14] - x[9]);
  const double settled = engine.max_overlap_ratio();
  std::printf("margin: column 1000 rough XD 0.01: max overlap %.3g R (landing), %.3g R settled; KE/(N M g R) peak %.3g, "
              "at 200 s %.3g, at 300 s %.3g; mean x creep 100-150 s %.3g R, 250-300 s %.3g R\n",
              deepest, settled, ke_peak, ke[19], ke[29], creep_early, creep_late);
  // Measured 0.59 R, at the landing and at rest alike: a bottom disc wedged in one of the rough
  // bed's wide gaps carries more than the close-packed estimate (0.2 R).
  CHECK(deepest < 0.75);
  CHECK(settled < 0.75);
  CHECK(ke[29] < 1e-7 * ke_peak);  // seven orders down from the landing
  CHECK(ke[29] < 0.5 * ke[19]);    // and still decaying, not stuck at a floor
  // Measured 1.0e-3 R with a cell list rebuilt every step and 2.0e-3 R with the neighbour list:
  // the summation order alone moves it at this level, so the bound is on the order, not the digit.
  CHECK(creep_late < 5e-3);        // under 0.005 R (5 cm) in the last 50 s
  CHECK(creep_late < creep_early); // and slowing
}

TEST_CASE("slow: steep smooth chutes either run stably or stop at a guard with exit 3 and never write NaN", "[slow][.]") {
  // Why hard: at 30 and 40 degrees the smooth bed cannot hold the flow back; the discs
  // accelerate for the whole run, impacts get harder and the collision time shorter, until the
  // step is too coarse. Either the run stays physical or a guard must stop it.
  const fs::path dir = fresh_dir("steep");
  for (const char* angle : {"30", "40"}) {
    for (auto [integrator, dt] : {std::pair{"gear-3/16", "5e-5"}, std::pair{"verlet-exact-damping", "1e-3"}}) {
      const fs::path out = dir / (std::string(angle) + "-" + (integrator[0] == 'g' ? "gear" : "xd") + ".h5");
      const auto r = chute::testing::shell(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                                           "/configs/paper-smooth-20.yaml -q --set chute.angle_deg=" + angle +
                                           " --set integration.integrator=" + integrator + " --set integration.dt=" +
                                           dt + " --set integration.end_time=" + (integrator[0] == 'g' ? "15" : "150") +
                                           " --set output.trajectory_interval=2000 -o " + out.string());
      INFO(angle << " degrees, " << integrator << ": " << r.output);
      REQUIRE((r.code == 0 || r.code == 3));
      if (r.code == 3) CHECK(r.output.find("guard '") != std::string::npos);
      for (const char* name : {"/particles/flow/position/value", "/particles/flow/velocity/value",
                               "/particles/flow/angular_velocity/value", "/observables/energy/total/value"})
        CHECK(all_finite(read_dataset_doubles(out.string(), name)));
      // Stable: the balance closes (the guard checks it at every sample; here the last one).
      const auto total = read_dataset_doubles(out.string(), "/observables/energy/total/value");
      const auto normal = read_dataset_doubles(out.string(), "/observables/energy/dissipated_normal/value");
      const auto shear = read_dataset_doubles(out.string(), "/observables/energy/dissipated_tangential/value");
      const auto kinetic = read_dataset_doubles(out.string(), "/observables/energy/kinetic_translational/value");
      const double in_play = normal.back() + shear.back() + kinetic.back();
      const double residual = std::abs(total.back() - total.front()) / in_play;
      std::printf("margin: smooth %s deg %s dt %s: exit %d, last residual %.3g, final KE %.3g J\n", angle,
                  integrator, dt, r.code, residual, kinetic.back());
      if (r.code == 0) CHECK(residual < 0.1);
    }
  }
}

TEST_CASE("slow: 20000 discs over thousands of cells stay finite with the cell list matching brute force", "[slow][.]") {
  // Why hard: about 20,000 occupied cells, ten thousand contacts; a cell-list bug at a column
  // seam or the periodic edge shows only in a large system, as a missed or doubled contact.
  const LoadedScene loaded = paper_scene("paper-rough-20.yaml",
                                         {"chute.length_R=2000", "particles.count=20000", "initial.first_row_height_R=2",
                                          "integration.integrator=verlet-exact-damping", "integration.dt=0.005",
                                          "integration.steps=1"});
  Engine engine = make_engine(loaded.scene);
  double deepest = 0;
  run_watched(engine, 400, 50, &deepest);
  REQUIRE(engine.state_is_finite());
  const std::size_t cells = engine.occupied_cells();
  // A sample of 300 discs: their contacts from the cell list against all 20,000 + bed discs.
  const Discs& d = engine.discs();
  const Chute& chute = engine.chute();
  const double L = chute.length;
  CellList list;
  list.build(d, chute.bed, L, 2 * 10.0);
  const std::size_t n = d.size();
  auto touching = [&](std::uint32_t a, std::uint32_t b) {
    auto at = [&](std::uint32_t e) {
      return e < n ? std::tuple{d.x[e], d.y[e], d.radius[e]} : std::tuple{chute.bed.x[e - n], chute.bed.y[e - n], chute.bed.radius[e - n]};
    };
    const auto [xa, ya, ra] = at(a);
    const auto [xb, yb, rb] = at(b);
    const double dx = minimum_image(xa - xb, L), dy = ya - yb;
    return dx * dx + dy * dy < (ra + rb) * (ra + rb);
  };
  std::set<std::uint32_t> sample;
  std::mt19937 rng(5);
  while (sample.size() < 300) sample.insert(static_cast<std::uint32_t>(rng() % n));
  std::set<std::pair<std::uint32_t, std::uint32_t>> from_cells, brute;
  list.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    if ((sample.count(a) || sample.count(b)) && touching(a, b)) from_cells.insert({std::min(a, b), std::max(a, b)});
  });
  for (std::uint32_t i : sample)
    for (std::uint32_t j = 0; j < n + chute.bed.size(); ++j)
      if (j != i && touching(i, j)) brute.insert({std::min(i, j), std::max(i, j)});
  std::printf("margin: 20000 discs: %zu occupied cells, max overlap %.3g R, %zu sampled contacts\n", cells, deepest,
              brute.size());
  CHECK(cells > 10000);
  CHECK(brute.size() > 100);  // the sample touches (the lattice has landed): not vacuous
  CHECK(from_cells == brute);
  CHECK(deepest < 0.5);
}

TEST_CASE("slow: a dense polydisperse flow with radii up to 3 to 1 stays stable with bounded overlaps", "[slow][.]") {
  // Why hard: a small disc between large ones has a quarter of their mass or less, so its
  // contacts are the stiffest and fastest of the packing; and the cell size follows the largest
  // disc, so small ones crowd each cell.
  const fs::path dir = fresh_dir("poly");
  const fs::path csv = dir / "poly.csv";
  {
    std::ofstream out(csv);
    out << "x,y,radius,mass\n";
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> radius(5.0, 15.0);  // ratio 3 at the extremes
    const double pitch = 31.0;                                 // > 2 x the largest radius
    for (int i = 0; i < 600; ++i) {
      const double r = radius(rng);
      // Same density as the paper's discs (M = 1 kg at R = 10 m): M ~ r^2.
      out << (i % 16 + 0.5) * pitch << "," << 30.0 + (i / 16) * pitch << "," << r << "," << r * r / 100.0 << "\n";
    }
  }
  // On the smooth bed: the rough bed's gaps are sized for R, and a disc of R/2 falls through
  // them (measured: the tunnelling guard trips at 56 s), so it is no bed for this mixture.
  const LoadedScene loaded = paper_scene("paper-smooth-20.yaml",
                                         {"initial.kind=file", "initial.file=" + csv.string(), "chute.length_R=50",
                                          "integration.integrator=verlet-exact-damping", "integration.dt=0.002",
                                          "integration.steps=1"});
  Engine engine = make_engine(loaded.scene);
  double deepest = 0;
  const ResidualWatch watch = run_watched(engine, 40000, 200, &deepest);  // 80 s: landing and flow
  const double residual = watch.max_between(0, watch.residual.size());
  std::printf("margin: polydisperse 3:1 600 discs XD 2e-3 80 s: max overlap %.3g of the smaller radius, max residual %.3g\n",
              deepest, residual);
  CHECK(deepest < 0.8);  // measured 0.66: a small disc landing between large ones
  CHECK(residual < 1e-3);
}

TEST_CASE("slow: each integrator just below its stability limit runs the paper scene stably", "[slow][.]") {
  // Why hard: docs/reports/accuracy.md's limits were bisected on 4 s of landing; a long run must hold
  // too (no late instability from the flow's collective modes).
  // Gear at 5.5e-5 s (0.92 of the 4 s limit) lets the energy residual reach 1 within 40 s with
  // no other guard tripping (docs/reports/robustness.md): its long-run limit is lower; 5e-5 s is used.
  for (auto [integrator, dt, seconds] : {std::tuple{"gear-3/16", 5.0e-5, 40.0}, std::tuple{"velocity-verlet", 5.0e-4, 150.0},
                                          std::tuple{"verlet-exact-damping", 0.06, 600.0}}) {
    const LoadedScene loaded = paper_scene("paper-smooth-20.yaml",
                                           {std::string("integration.integrator=") + integrator,
                                            "integration.dt=" + std::to_string(dt), "integration.steps=1"});
    Engine engine = make_engine(loaded.scene);
    const long steps = std::lround(seconds / dt);
    double deepest = 0;
    INFO(integrator << " at " << dt);
    const ResidualWatch watch = run_watched(engine, steps, std::max(1L, steps / 400), &deepest);
    const double residual = watch.max_between(0, watch.residual.size());
    std::printf("margin: %s at %g s for %g s: max overlap %.3g R, max residual %.3g\n", integrator, dt, seconds, deepest,
                residual);
    CHECK(deepest < 1.0);
    CHECK(residual < 0.1);
  }
}

TEST_CASE("slow: each integrator just above its stability limit stops at a guard with its message - not NaN", "[slow][.]") {
  const fs::path dir = fresh_dir("above");
  for (auto [integrator, dt] : {std::pair{"gear-3/16", "7e-5"}, std::pair{"velocity-verlet", "8e-4"},
                                std::pair{"verlet-exact-damping", "0.1"}}) {
    const fs::path out = dir / (std::string(integrator).substr(0, 4) + ".h5");
    const auto r = chute::testing::shell(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                                         "/configs/paper-smooth-20.yaml -q --set integration.integrator=" + integrator +
                                         " --set integration.dt=" + dt + " --set integration.end_time=40 -o " +
                                         out.string());
    INFO(integrator << " at " << dt << ": " << r.output);
    std::printf("margin: %s at %s s: exit %d: %s\n", integrator, dt, r.code,
                r.output.substr(0, r.output.find(';')).c_str());
    CHECK(r.code == 3);
    CHECK(r.output.find("guard '") != std::string::npos);
    CHECK(r.output.find("try a smaller integration.dt") != std::string::npos);
    for (const char* name : {"/particles/flow/position/value", "/particles/flow/velocity/value",
                             "/failure/position", "/failure/velocity"})
      CHECK(all_finite(read_dataset_doubles(out.string(), name)));
  }
}

TEST_CASE("slow: a 3 to 1 bidisperse pile drawn from the scene settles on the rough bed with bounded overlaps", "[slow][.]") {
  // Why hard: a lattice start of particles.radius as a distribution (configs/bidisperse-rough-20.yaml,
  // level): 75 discs of 3 R and 9 M fall up to 78 R onto 225 of R and M; a small disc caught
  // under a large one takes nine times its own weight per contact, its contacts are the
  // stiffest and fastest of the pile, and the rough bed's gaps (sized for R) must hold it.
  const LoadedScene loaded = paper_scene("bidisperse-rough-20.yaml", {"chute.angle_deg=0", "integration.steps=1"});
  Engine engine = make_engine(loaded.scene);
  const std::size_t n = engine.discs().size();
  REQUIRE(n == 300);
  long large = 0;
  for (double r : engine.discs().radius) large += r == 30.0;
  REQUIRE(large == 75);  // exactly a quarter, as the scene asks
  auto kinetic = [&] {
    const EnergySample e = engine.energy();
    return e.kinetic_translational + e.kinetic_rotational;
  };
  double deepest = 0, ke_peak = 0;
  std::vector<double> ke;  // every 10 s
  ResidualWatch watch;
  watch.sample(engine);
  for (int k = 0; k < 12; ++k) {  // 120 s at dt = 1e-3 s: the fall, the landing, the settling
    for (int c = 0; c < 10; ++c) {
      engine.advance(1000);
      INFO("step " << engine.step() << ": " << chute::name_of(engine.trip().guard));
      REQUIRE_FALSE(engine.trip().tripped());
      deepest = std::max(deepest, engine.max_overlap_ratio());
      watch.sample(engine);
      ke_peak = std::max(ke_peak, kinetic());
    }
    ke.push_back(kinetic());
  }
  const double residual = watch.max_between(0, watch.residual.size());
  const Discs& d = engine.discs();
  double lowest = INFINITY;
  for (std::size_t i = 0; i < n; ++i) lowest = std::min(lowest, d.y[i]);
  CHECK(all_finite(d.x));
  CHECK(all_finite(d.y));
  CHECK(all_finite(d.vx));
  CHECK(all_finite(d.vy));
  std::printf("margin: bidisperse 3:1 pile 300 discs rough XD 1e-3 120 s: max overlap %.3g of the smaller radius, "
              "max residual %.3g, KE peak %.3g J, at 60 s %.3g J, at 120 s %.3g J, lowest centre %.3g m\n",
              deepest, residual, ke_peak, ke[5], ke[11], lowest);
  // Measured 0.57 of the smaller radius at the landing (as the monodisperse column's 0.59),
  // a residual of 1.1e-6, and the kinetic energy 1.4e-6 of its peak at 120 s, 0.36 of its value at 60 s.
  CHECK(deepest < 0.75);
  CHECK(residual < 1e-3);
  CHECK(lowest > 0);                   // no disc through the bed
  CHECK(ke[11] < 1e-5 * ke_peak);      // settled: five orders down from the fall
  CHECK(ke[11] < 0.5 * ke[5]);         // and still decaying, not stuck at a floor
}
