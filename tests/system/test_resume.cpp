// run --resume: a run stopped at any point and continued from its checkpoint writes exactly the
// bytes an uninterrupted run writes (positions, images, velocities, spins, every energy series),
// for every integrator; a stale or damaged checkpoint falls back to the older slot; a finished
// run or a file without checkpoint is refused with a clear message.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>

#include "run/engine.hpp"
#include "support/run_series.hpp"
#include "support/kinds_printing.hpp"
#include "run/run_driver.hpp"
#include "core/errors.hpp"
#include "io/disc_reader.hpp"
#include "io/run_reader.hpp"
#include "io/run_writer.hpp"
#include "scene/scene_loader.hpp"
#include "support/child_process.hpp"
#include "support/shell_support.hpp"

using namespace chute;
using chute::testing::require_identical_series;
namespace fs = std::filesystem;

namespace {

using chute::testing::quoted;
using chute::testing::shell;
fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("resume", name); }

// 40 discs dropped from just above the smooth bed, landing and starting to flow, friction (and
// so rotation) on: many contacts open and close across every checkpoint. Two seconds of flow in
// `steps` steps; 100 energy samples, 20 frames, 5 flushes.
std::string scene_yaml(const std::string& integrator, double dt, long steps) {
  return "chute: {angle_deg: 20, length_R: 15}\n"
         "bed: {type: smooth}\n"
         "particles: {count: 40}\n"
         "initial: {first_row_height_R: 1.8, disturbance_R: 0.05}\n"
         "effects: {normal_damping: true, friction: haff_werner, gravity: true}\n"
         "integration: {integrator: " + integrator + ", dt: " + std::to_string(dt) + ", steps: " +
         std::to_string(steps) + "}\n"
         "output: {energy_interval: " + std::to_string(steps / 100) + ", trajectory_interval: " +
         std::to_string(steps / 20) + ", flush_interval: " + std::to_string(steps / 5) + "}\n";
}


RunSummary run_to(const LoadedScene& loaded, const fs::path& out, long stop_at = -1) {
  RunOptions options;
  options.output_path = out.string();
  options.stop_at_step = stop_at;
  return run_scene(loaded, options);
}

// A completed run of the test scene and the same scene stopped after step 730, with its two
// checkpoints (the flush at 600 and the stop), for the cases that alter the stopped file with
// h5py before resuming it.
struct FullAndStopped {
  fs::path full, cut;
  StoredRun stored;  // the stopped file as read before any change
};
FullAndStopped full_and_stopped(const std::string& name, const std::string& integrator, double dt) {
  const fs::path dir = fresh_dir(name);
  const LoadedScene loaded = load_scene_text(scene_yaml(integrator, dt, 1000), "resume-test");
  FullAndStopped f{dir / "full.h5", dir / "cut.h5", {}};
  REQUIRE(run_to(loaded, f.full).status == chute::RunStatus::completed);
  const RunSummary stopped = run_to(loaded, f.cut, 730);
  REQUIRE(stopped.status == chute::RunStatus::interrupted);
  f.stored = read_stored_run(f.cut.string());
  REQUIRE(f.stored.checkpoints.size() == 2);
  REQUIRE(f.stored.checkpoints[0].step == stopped.steps_done);
  REQUIRE(f.stored.checkpoints[1].step == 600);
  return f;
}

// Runs a Python statement on the file `path`, opened read-write with h5py as f.
void alter_with_h5py(const fs::path& path, const std::string& statement) {
  const auto r = shell(std::string(CHUTE_PYTHON) + " -c \"import h5py; f = h5py.File('" + path.string() + "', 'r+'); " +
                       statement + "\"");
  INFO(r.output);
  REQUIRE(r.code == 0);
}

}  // namespace

TEST_CASE("resume: every integrator continues bit for bit after a stop between checkpoints", "[resume]") {
  const fs::path dir = fresh_dir("kinds");
  for (auto [integrator, dt] : {std::pair{"gear-3/16", 5e-5}, std::pair{"gear-3/20", 5e-5},
                                std::pair{"velocity-verlet", 2e-4}, std::pair{"verlet-exact-damping", 2e-3}}) {
    INFO(integrator);
    const long steps = std::lround(2.0 / dt);
    const LoadedScene loaded = load_scene_text(scene_yaml(integrator, dt, steps), "resume-test");
    const fs::path full = dir / "full.h5", cut = dir / "cut.h5";
    fs::remove(full), fs::remove(cut);
    REQUIRE(run_to(loaded, full).status == chute::RunStatus::completed);
    // Stopped at the first check from 71 % of the run on: between two flushes, so the
    // checkpoint written at the stop is the one resumed from.
    const RunSummary stopped = run_to(loaded, cut, steps * 71 / 100 + 3);
    REQUIRE(stopped.status == chute::RunStatus::interrupted);
    REQUIRE(stopped.steps_done < steps);
    REQUIRE(stopped.steps_done % (steps / 5) != 0);
    // Not vacuous: the discs are in contact when the run stops (stored elastic energy).
    CHECK(read_dataset_doubles(cut.string(), "/observables/energy/elastic/value").back() > 0);
    CHECK(read_dataset_doubles(cut.string(), "/particles/flow/position/step").size() <
          read_dataset_doubles(full.string(), "/particles/flow/position/step").size());
    const RunSummary resumed = resume_run(cut.string(), {});
    CHECK(resumed.status == chute::RunStatus::completed);
    CHECK(resumed.first_step == stopped.steps_done);
    CHECK(resumed.steps_done == steps);
    require_identical_series(full, cut);
  }
}

TEST_CASE("resume: a damaged newest checkpoint falls back to the older slot and drops the later rows", "[resume]") {
  // What a kill in the middle of a checkpoint write leaves: the slot's checksum fails. The
  // older slot is 140 steps behind, so the file holds rows past it that must be truncated.
  if (shell(std::string(CHUTE_PYTHON) + " -c 'import h5py'").code != 0) {
    WARN("h5py missing: damaged-checkpoint case not run");
    return;
  }
  const FullAndStopped f = full_and_stopped("damaged", "verlet-exact-damping", 2e-3);
  alter_with_h5py(f.cut, "a = f['checkpoint/slot" + std::to_string(f.stored.checkpoints[0].slot) +
                             "/arrays']; v = a[()]; v[0, 0] += 1e-9; a[...] = v");
  const StoredRun after = read_stored_run(f.cut.string());
  REQUIRE(after.checkpoints.size() == 1);
  CHECK(after.checkpoints[0].step == 600);
  // Rows past step 600 exist (energy samples and frames up to the stop) and must go.
  CHECK(after.energy_steps.back() > 600);
  CHECK(after.frame_steps.back() > 600);
  const RunSummary resumed = resume_run(f.cut.string(), {});
  CHECK(resumed.first_step == 600);
  require_identical_series(f.full, f.cut);
}

TEST_CASE("resume: a newest checkpoint whose rows are not all in the file falls back to the older slot", "[resume]") {
  // What a kill between the rows and the flush leaves: the newest slot is sound, but energy rows
  // up to its step are missing. read_stored_run keeps the arrays of the newest slot only, so the
  // older one is read from the file again.
  if (shell(std::string(CHUTE_PYTHON) + " -c 'import h5py'").code != 0) {
    WARN("h5py missing: missing-rows case not run");
    return;
  }
  const FullAndStopped f = full_and_stopped("rows", "gear-3/16", 1e-4);
  CHECK_FALSE(f.stored.checkpoints[0].arrays.empty());
  CHECK(f.stored.checkpoints[1].arrays.empty());
  // Energy rows every 10 steps: 61 up to step 600, more for the newest slot; keep 65.
  alter_with_h5py(f.cut, "g = f['observables/energy']; [g[k][s].resize(65, axis=0) for k in g for s in g[k] "
                         "if isinstance(g[k][s], h5py.Dataset)]");
  const RunSummary resumed = resume_run(f.cut.string(), {});
  CHECK(resumed.first_step == 600);
  require_identical_series(f.full, f.cut);
}

TEST_CASE("resume: a completed run and a file without checkpoint are refused with a clear message", "[resume]") {
  const fs::path dir = fresh_dir("refuse");
  const LoadedScene loaded = load_scene_text(scene_yaml("verlet-exact-damping", 2e-3, 500), "resume-test");
  const fs::path done = dir / "done.h5";
  REQUIRE(run_to(loaded, done).status == chute::RunStatus::completed);
  try {
    resume_run(done.string(), {});
    FAIL("a completed run was resumed");
  } catch (const UsageError& e) {
    CHECK(std::string(e.what()).find("already completed") != std::string::npos);
  }
  const auto cli = shell(std::string(CHUTE_BINARY) + " run --resume " + done.string());
  INFO(cli.output);
  CHECK(cli.code == 1);
  CHECK(cli.output.find("already completed") != std::string::npos);
  // A file with only the header (a writer that never reached its first checkpoint).
  const fs::path bare = dir / "bare.h5";
  {
    RunMetadata meta;
    meta.scene_yaml_resolved = loaded.resolved_yaml;
    StaticData fixed;
    fixed.flow_radius = fixed.flow_mass = fixed.flow_inertia = std::vector<double>(40, 1.0);
    RunWriter::create(bare.string(), false, meta, fixed)->close();
  }
  try {
    resume_run(bare.string(), {});
    FAIL("a file without checkpoint was resumed");
  } catch (const UsageError& e) {
    CHECK(std::string(e.what()).find("no complete checkpoint") != std::string::npos);
  } catch (const IoError& e) {
    FAIL("IoError instead of the no-checkpoint message: " << e.what());
  }
  // The command line: --resume takes no scene, and --set cannot change a stored scene.
  CHECK(shell(std::string(CHUTE_BINARY) + " run x.yaml --resume " + done.string()).code == 1);
  CHECK(shell(std::string(CHUTE_BINARY) + " run --resume " + done.string() + " --set seed=2").code == 1);
  CHECK(shell(std::string(CHUTE_BINARY) + " run --resume " + (dir / "missing.h5").string()).code == 4);
}

TEST_CASE("resume: after SIGKILL at a random moment the resumed run ends on the uninterrupted final frame", "[resume]") {
  // A kill leaves the file as of its last flush (or mid-flush); no h5clear is needed (the
  // superblock, version 0, has no status flag).
  const fs::path dir = fresh_dir("sigkill");
  const std::string base = std::string(CHUTE_BINARY) + " run " + CHUTE_SOURCE_DIR +
                           "/configs/quick-smooth-20.yaml -q --set integration.end_time=20 "
                           "--set output.flush_interval=5000 --set output.trajectory_interval=5000 ";
  const fs::path full = dir / "full.h5", killed = dir / "killed.h5";
  REQUIRE(shell(base + "-o " + full.string()).code == 0);
  std::mt19937 rng(Catch::rngSeed());
  const double delay = std::uniform_real_distribution<double>(0.2, 0.7)(rng);
  INFO("killed after " << delay << " s");
  const auto kill = shell("(" + base + "-o " + killed.string() + " & pid=$!; sleep " + std::to_string(delay) +
                          "; kill -9 $pid; wait $pid) > /dev/null 2>&1; exit 0");
  REQUIRE(kill.code == 0);
  const StoredRun stored = read_stored_run(killed.string());
  REQUIRE(stored.status == "running");  // really killed mid-run
  REQUIRE_FALSE(stored.checkpoints.empty());
  const auto resumed = shell(std::string(CHUTE_BINARY) + " run -q --resume " + killed.string());
  INFO(resumed.output);
  REQUIRE(resumed.code == 0);
  const auto frames = [](const fs::path& p) { return read_dataset_doubles(p.string(), "/particles/flow/position/value"); };
  const std::vector<double> a = frames(full), b = frames(killed);
  REQUIRE(a.size() == b.size());
  const std::size_t frame = 100 * 2;  // the last frame: 100 discs, x and y
  CHECK(std::memcmp(a.data() + a.size() - frame, b.data() + b.size() - frame, frame * sizeof(double)) == 0);
  require_identical_series(full, killed);
}

namespace {

bool same_bytes(const fs::path& a, const fs::path& b) {
  return chute::testing::slurp(a) == chute::testing::slurp(b);
}

// The output of `run --resume` on `file`, which must refuse it (exit 4) and leave it byte for byte.
std::string refused_resume(const fs::path& file) {
  const fs::path before = file.string() + ".before";
  fs::copy_file(file, before);
  const auto r = shell(std::string(CHUTE_BINARY) + " run -q --resume " + quoted(file));
  INFO(r.output);
  CHECK(r.code == 4);
  CHECK(same_bytes(file, before));
  return r.output;
}

// True, with a warning naming the case, when /usr/bin/python3 has no h5py to alter a file with.
bool without_h5py(const std::string& what) {
  if (shell(std::string(CHUTE_PYTHON) + " -c 'import h5py'").code == 0) return false;
  WARN("h5py missing: " << what << " not run");
  return true;
}

}  // namespace

TEST_CASE("resume: when both checkpoint slots fail their checksum the refusal names both", "[resume]") {
  if (without_h5py("both-slots-damaged case")) return;
  const FullAndStopped f = full_and_stopped("both-damaged", "verlet-exact-damping", 2e-3);
  alter_with_h5py(f.cut, "[f['checkpoint/slot%d/arrays' % k].__setitem__((0, 0), f['checkpoint/slot%d/arrays' % k][0, 0] "
                         "+ 1e-9) for k in (0, 1)]");
  const std::string refusal = refused_resume(f.cut);
  INFO(refusal);
  for (const CheckpointRecord& c : f.stored.checkpoints)
    CHECK(refusal.find("checkpoint slot " + std::to_string(c.slot) + " (step " + std::to_string(c.step) +
                       ") fails its checksum") != std::string::npos);
  CHECK(refusal.find("first flush") == std::string::npos);
}

TEST_CASE("resume: checkpoints and scene copied from another run's file are refused - naming the slot", "[resume]") {
  if (without_h5py("transplanted-checkpoint case")) return;
  // Run B is run A's scene at another angle, stopped at the same step: its slots and its scene
  // put into A's file agree with each other and with the rows A holds, so only the run they
  // belong to tells them apart.
  const FullAndStopped a = full_and_stopped("transplant", "verlet-exact-damping", 2e-3);
  std::string other_yaml = scene_yaml("verlet-exact-damping", 2e-3, 1000);
  other_yaml.replace(other_yaml.find("angle_deg: 20"), 13, "angle_deg: 25");
  const fs::path b = a.cut.parent_path() / "other.h5";
  REQUIRE(run_to(load_scene_text(other_yaml, "resume-test"), b, 730).status == chute::RunStatus::interrupted);
  alter_with_h5py(a.cut, "g = h5py.File('" + b.string() + "', 'r'); del f['checkpoint']; g.copy('checkpoint', f); "
                         "del f['parameters/scene_resolved_yaml']; g.copy('parameters/scene_resolved_yaml', "
                         "f['parameters']); f.close()");
  const std::string refusal = refused_resume(a.cut);
  INFO(refusal);
  CHECK(refusal.find("was written by another run") != std::string::npos);
  CHECK(refusal.find("checkpoint slot ") != std::string::npos);
  const auto verify = shell(std::string(CHUTE_BINARY) + " verify " + quoted(a.cut));
  INFO(verify.output);
  CHECK(verify.code == 4);
  CHECK(verify.output.find("was written by another run") != std::string::npos);
}
