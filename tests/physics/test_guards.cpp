// Guards: each trips on the step the state turns unphysical, names the discs, and the run
// keeps the last good state; a scene can downgrade them to warnings. And bitwise determinism.

#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "run/engine.hpp"
#include "support/kinds_printing.hpp"
#include "support/run_series.hpp"
#include "support/shell_support.hpp"
#include "support/test_support.hpp"

using namespace chute;
namespace fs = std::filesystem;

namespace {

using chute::testing::shell;
fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("guards", name); }



Scene small_chute(IntegratorKind kind, double dt) {
  Scene s;
  s.particles.count = 100;
  s.chute.length_R = 25;
  s.integration.integrator = kind;
  s.integration.dt = dt;
  return s;
}

std::pair<int, std::string> shell_pair(const std::string& command) {
  const auto r = shell(command);
  return {r.code, r.output};
}

}  // namespace

TEST_CASE("guards: Gear at the paper's dt trips a guard on the step it goes wrong, not later", "[guards]") {
  // gamma_N dt = 1 is 17 times Gear's measured limit (docs/reports/accuracy.md): the landing blows up.
  Engine engine = make_engine(small_chute(IntegratorKind::gear_3_16, 1e-3));
  long before = 0;
  while (!engine.trip().tripped() && engine.step() < 5000) {
    before = engine.step();
    engine.advance(200);
  }
  const GuardTrip& trip = engine.trip();
  REQUIRE(trip.tripped());
  CHECK(engine.step() == trip.step);  // the kernel stopped right after the bad step
  CHECK(trip.step > before);
  CHECK((trip.guard == chute::Guard::step_length || trip.guard == chute::Guard::overlap || trip.guard == chute::Guard::non_finite_state));
  CHECK_FALSE(trip.particles.empty());
  CHECK(trip.value > trip.limit);
}

TEST_CASE("guards: a stable method on the same scene trips nothing", "[guards]") {
  Engine engine = make_engine(small_chute(IntegratorKind::verlet_exact_damping, 1e-3));
  engine.advance(5000);
  CHECK_FALSE(engine.trip().tripped());
  CHECK(engine.step() == 5000);
}

TEST_CASE("guards: a disc below the bed's centre line trips the tunnelling guard at once", "[guards]") {
  Scene s = small_chute(IntegratorKind::velocity_verlet, 1e-4);
  Chute chute = build_chute(s);
  Discs d = testing::discs_of(2, 10.0, 1.0);
  d.x = {100.0, 300.0};
  d.y = {50.0, -50.0};  // disc 1 is already through the bed, clear of every bed disc
  Engine engine(s, chute, d);
  engine.advance(100);
  REQUIRE(engine.trip().tripped());
  CHECK(engine.trip().guard == chute::Guard::below_bed);
  CHECK(engine.trip().particles == std::vector<std::int64_t>{1});
  CHECK(engine.trip().step == 1);
}

TEST_CASE("guards: the CLI stops with exit 3 and writes the last good state and what tripped", "[guards]") {
  const fs::path dir = fresh_dir("stop");
  const fs::path out = dir / "blown.h5";
  // Energy samples every 200 steps, so that a guard that names the discs trips before the energy
  // balance does (sampled every 0.01 s, i.e. 10 steps here, the balance guard stops the run first).
  const auto [code, text] = shell_pair(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                                  "/configs/quick-smooth-20.yaml --set integration.dt=0.001 "
                                  "--set output.energy_interval=200 -q -o " + out.string());
  INFO(text);
  CHECK(code == 3);
  CHECK(text.find("guard '") != std::string::npos);
  CHECK(text.find(" disc ") != std::string::npos);
  const std::string py = std::string(CHUTE_PYTHON) + " -c \"import h5py, numpy as np, sys; f = h5py.File('" + out.string() +
                         "'); g = f['failure']; x = g['position'][()]; "
                         "sys.exit(0 if np.all(np.isfinite(x)) and x.shape == (100, 2) and g.attrs['last_good_step'] < g.attrs['trip_step'] "
                         "and len(g['particles']) >= 1 and f['parameters/run_status'].attrs['status'] == 'numerical_failure' else 1)\"";
  if (shell(std::string(CHUTE_PYTHON) + " -c 'import h5py'").code != 0) {
    WARN("h5py missing: /failure not checked");
    return;
  }
  const auto [ok, why] = shell_pair(py);
  INFO(why);
  CHECK(ok == 0);
}

TEST_CASE("guards: on_trip warn records the warning and runs to the end", "[guards]") {
  const fs::path dir = fresh_dir("warn");
  const fs::path out = dir / "warned.h5";
  // The split method at 8e-3 s is stable (limit 0.082 s); a strict step guard (0.005 R per step,
  // i.e. 6 m/s) trips when the lattice lands at 12 m/s.
  const auto [code, text] = shell_pair(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                                  "/configs/quick-smooth-20.yaml --set integration.integrator=verlet-exact-damping "
                                  "--set integration.dt=0.008 --set guards.max_step_fraction=0.005 "
                                  "--set guards.on_trip=warn -q -o " + out.string());
  INFO(text);
  CHECK(code == 0);
  CHECK(text.find("warning: guard 'step length'") != std::string::npos);
  const auto [dump_code, dump] = shell_pair("h5dump -a /parameters/run_status/message -a /parameters/run_status/status " + out.string());
  CHECK(dump.find("completed") != std::string::npos);
  CHECK(dump.find("warning: guard 'step length'") != std::string::npos);
}

TEST_CASE("determinism: the same scene and seed give byte-identical trajectories", "[guards][determinism]") {
  const fs::path dir = fresh_dir("determinism");
  for (const char* integrator : {"gear-3/16", "verlet-exact-damping"}) {
    for (int run = 0; run < 2; ++run) {
      const fs::path out = dir / ("run" + std::to_string(run) + ".h5");
      const auto [code, text] = shell_pair(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                                      "/configs/quick-smooth-20.yaml --set integration.end_time=1 --set seed=7 "
                                      "--set integration.integrator=" + integrator + " -q --overwrite -o " + out.string());
      REQUIRE(code == 0);
    }
    // The same shapes, types and bits (scripts/tools/h5same), of 11 frames of 100 discs.
    const auto same = chute::testing::h5same(dir / "run0.h5", dir / "run1.h5",
                                             {"/particles/flow/position/value", "/particles/flow/velocity/value",
                                              "/particles/flow/angular_velocity/value", "/observables/energy/total/value"});
    INFO(integrator << ": " << same.output);
    CHECK(same.code == 0);
    const auto [dims_code, header] =
        shell_pair("h5dump -H -d /particles/flow/position/value " + chute::testing::quoted(dir / "run0.h5"));
    CHECK(header.find("( 11, 100, 2 )") != std::string::npos);
  }
}

TEST_CASE("guards: the energy-balance guard stops Verlet's gas at the paper's dt", "[guards]") {
  // Verlet at dt = 1e-3 s turns the packing into a gas without any overlap or step-length guard
  // tripping (docs/model.md): only the energy balance shows that energy is being created.
  const fs::path dir = fresh_dir("energy");
  const std::string base = std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                           "/configs/paper-smooth-20.yaml --set integration.end_time=4 -q --overwrite "
                           "--set output.trajectory_interval=0 --set integration.integrator=velocity-verlet ";
  const auto gas = shell(base + "--set integration.dt=0.001 -o " + (dir / "gas.h5").string());
  INFO(gas.output);
  CHECK(gas.code == 3);
  CHECK(gas.output.find("guard 'energy balance'") != std::string::npos);
  // The same method at a step inside its measured limit closes the balance and runs through.
  const auto fine = shell(base + "--set integration.dt=0.0002 -o " + (dir / "fine.h5").string());
  INFO(fine.output);
  CHECK(fine.code == 0);
}

TEST_CASE("guards: friction that does work (eq. 6 as printed) is booked, not taken for an unstable step", "[guards]") {
  // As printed, eq. 6's friction does positive work: the ledger books it as negative dissipation.
  // Counted with its sign, that dissipation would cancel the energy it made in the energy in play,
  // and the guard would stop this run (before 8 s) over a balance that closes.
  const fs::path dir = fresh_dir("printed");
  const fs::path out = dir / "printed.h5";
  const auto run = shell(std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                         "/configs/reproduce/rough-20.yaml --set seed=4 --set integration.end_time=8 -q "
                         "--set effects.clamp_normal_force=true --set effects.slip_velocity=as_printed "
                         "--set output.trajectory_interval=0 --set clusters.interval=0 --set profiles.interval=0 -o " +
                         out.string());
  INFO(run.output);
  CHECK(run.code == 0);
  CHECK(run.output.find("energy balance") == std::string::npos);
  // The friction did work, and the balance closed all the same.
  const auto ledger = shell("/usr/bin/python3 -c \"import h5py; e = h5py.File('" + out.string() +
                            "')['observables/energy']; d = e['dissipated_tangential/value'][-1]; "
                            "E = e['total/value'][()]; r = e['kinetic_rotational/value'][-1]; "
                            "print('negative' if d < -1e3 else 'not', abs(E[-1] - E[0]) / r)\"");
  INFO(ledger.output);
  REQUIRE(ledger.code == 0);
  CHECK(ledger.output.rfind("negative", 0) == 0);
  CHECK(std::stod(ledger.output.substr(ledger.output.find(' ') + 1)) < 1e-4);
}
