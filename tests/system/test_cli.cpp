// The command line end to end: run a small scene, read the HDF5 file back with h5py
// (tests/check_run_output.py) and h5dump; bad scenes, existing outputs and blow-ups give the
// documented exit codes and messages.

#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "support/child_process.hpp"
#include "support/shell_support.hpp"

namespace fs = std::filesystem;

namespace {

using Result = chute::testing::ShellResult;
using chute::testing::quoted;
using chute::testing::shell;
using chute::testing::slurp;
fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("cli", name); }



fs::path write(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

const std::string kBinary = CHUTE_BINARY;

// 30 discs, 40,000 Gear steps (2 s of landing and flow): well under a second.
const char* kSmallScene = R"(chute:
  angle_deg: 20
  length_R: 12
bed:
  type: smooth
particles:
  count: 30
integration:
  integrator: gear-3/16
  dt: 5.0e-5
  steps: 40000
output:
  energy_interval: 200
  trajectory_interval: 2000
effects:
  normal_damping: true
  friction: haff_werner
  gravity: true
)";

bool have_h5py() { return shell(std::string(CHUTE_PYTHON) + " -c 'import h5py'").code == 0; }

const std::string kRender = std::string(CHUTE_SOURCE_DIR) + "/scripts/tools/render";

// The small scene for 4000 steps: 3 trajectory frames.
fs::path short_run(const fs::path& dir) {
  const fs::path scene = write(dir / "small.yaml", kSmallScene);
  const fs::path run = dir / "run.h5";
  const Result r = shell(kBinary + " run " + quoted(scene) + " --set integration.steps=4000 -q -o " + quoted(run));
  INFO(r.output);
  REQUIRE(r.code == 0);
  return run;
}

// Every command that writes, with OUT standing for its output, and the run it reads as RUN.
std::vector<std::string> writing_commands(const fs::path& run) {
  const std::string r = quoted(run);
  return {kBinary + " export " + r + " --format extxyz --overwrite -q -o OUT",
          kBinary + " export " + r + " --format lammps-dump --overwrite -q -o OUT",
          kBinary + " export " + r + " --xdmf -q -o OUT",
          kBinary + " cg " + r + " --overwrite -q -o OUT",
          kRender + " " + r + " --frame 0 --width 400 -q -o OUT",
          kRender + " " + r + " --width 400 -q -o OUT"};
}

// The command with OUT replaced by `out`, given a name its tool accepts (render wants .png or
// .mp4, the sidecar .xdmf), under a time limit: opening a FIFO must never hang it.
Result run_writing(std::string command, const fs::path& out) {
  command.replace(command.find("OUT"), 3, quoted(out));
  return shell("timeout -s KILL 120 " + command);
}

std::string output_name(const std::string& command, const std::string& stem) {
  if (command.find("--xdmf") != std::string::npos) return stem + ".xdmf";
  if (command.find("--frame") != std::string::npos) return stem + ".png";
  if (command.find("render") != std::string::npos) return stem + ".mp4";
  return stem + ".out";
}

// Refused with exit 4, one line (after render's usage) naming the output, and `what` in it.
void check_refused(const Result& r, const fs::path& out, const std::string& what) {
  INFO(r.output);
  CHECK(r.code == 4);
  CHECK(r.output.find(out.string()) != std::string::npos);
  CHECK(r.output.find(what) != std::string::npos);
  CHECK(r.output.find("Traceback") == std::string::npos);
}

struct stat status_of(const fs::path& path) {
  struct stat st{};
  REQUIRE(::lstat(path.c_str(), &st) == 0);
  return st;
}

// The files of a folder, by name.
std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename().string());
  return names;
}

}  // namespace

TEST_CASE("cli: a small run writes a complete - self-consistent HDF5 file", "[cli]") {
  const fs::path dir = fresh_dir("run");
  const fs::path scene = write(dir / "small.yaml", kSmallScene);
  const fs::path out = dir / "small.h5";
  const Result r = shell(kBinary + " run " + scene.string() + " -o " + out.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("output: " + out.string()) != std::string::npos);
  CHECK(shell("h5dump -H " + out.string()).code == 0);
  if (!have_h5py()) {
    WARN("h5py missing for " CHUTE_PYTHON ": skipping the dataset checks");
    return;
  }
  const Result check = shell(std::string(CHUTE_PYTHON) + " " + CHUTE_SOURCE_DIR +
                             "/tests/support/check_run_output.py " + out.string() + " 30 40000 200 2000 5e-5");
  INFO(check.output);
  CHECK(check.code == 0);
}

TEST_CASE("cli: --set overrides a key and is recorded in the file", "[cli]") {
  const fs::path dir = fresh_dir("set");
  const fs::path scene = write(dir / "small.yaml", kSmallScene);
  const fs::path out = dir / "steep.h5";
  const Result r = shell(kBinary + " run " + scene.string() + " --set chute.angle_deg=25 --set integration.steps=500 -o " +
                         out.string() + " -q");
  INFO(r.output);
  REQUIRE(r.code == 0);
  const Result dump = shell("h5dump -a /parameters/angle_deg -d /parameters/overrides " + out.string());
  CHECK(dump.output.find("25") != std::string::npos);
  CHECK(dump.output.find("chute.angle_deg=25") != std::string::npos);
  CHECK(dump.output.find("integration.steps=500") != std::string::npos);
}

TEST_CASE("cli: bad scenes exit 2 naming the key - the line and the valid range", "[cli]") {
  const fs::path dir = fresh_dir("bad");
  struct Case { const char* what; std::string text; std::vector<std::string> expected; };
  std::string scene = kSmallScene;
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = scene;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const Case cases[] = {
      {"out of range", replaced("angle_deg: 20", "angle_deg: 95"), {"chute.angle_deg", ":2:", "95", "-90 < angle_deg < 90"}},
      {"wrong type", replaced("count: 30", "count: many"), {"particles.count", ":7:", "many"}},
      {"unknown key", replaced("angle_deg: 20", "angel_deg: 20"), {"angel_deg", ":2:", "did you mean 'chute.angle_deg'"}},
      {"missing key", replaced("  dt: 5.0e-5\n", ""), {"integration.dt", "required"}},
      {"malformed", replaced("type: smooth", "type: [smooth"), {"YAML"}},
      {"negative dt", replaced("dt: 5.0e-5", "dt: -1"), {"integration.dt", ":10:", "dt > 0"}},
  };
  for (const Case& c : cases) {
    const fs::path path = write(dir / "bad.yaml", c.text);
    const Result r = shell(kBinary + " run " + path.string() + " -o " + (dir / "never.h5").string());
    INFO(c.what << ":\n" << r.output);
    CHECK(r.code == 2);
    for (const auto& piece : c.expected) CHECK(r.output.find(piece) != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "never.h5"));  // rejected before any work started
    CHECK(shell(kBinary + " check " + path.string()).code == 2);
  }
  const Result bad_set = shell(kBinary + " check " + write(dir / "ok.yaml", scene).string() + " --set chute.angle_dg=3");
  CHECK(bad_set.code == 2);
  CHECK(bad_set.output.find("did you mean 'chute.angle_deg'") != std::string::npos);
}

TEST_CASE("cli: an existing output is kept unless --overwrite: unreadable inputs exit 4", "[cli]") {
  const fs::path dir = fresh_dir("io");
  const fs::path scene = write(dir / "small.yaml", kSmallScene);
  const fs::path out = write(dir / "precious.h5", "not yours to replace");
  const std::string run = kBinary + " run " + scene.string() + " --set integration.steps=100 -q -o " + out.string();
  const Result refused = shell(run);
  CHECK(refused.code == 4);
  CHECK(refused.output.find("--overwrite") != std::string::npos);
  std::ifstream in(out);
  const std::string kept((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(kept == "not yours to replace");
  CHECK(shell(run + " --overwrite").code == 0);
  CHECK(shell(kBinary + " run " + (dir / "missing.yaml").string()).code == 4);
  CHECK(shell(kBinary + " run " + scene.string() + " -q -o " + (dir / "no/such/dir/x.h5").string()).code == 4);
}

TEST_CASE("cli: the paper's literal time step blows Gear up: exit 3 - the file says why", "[cli]") {
  const fs::path dir = fresh_dir("blowup");
  const fs::path out = dir / "blown.h5";
  const Result r = shell(kBinary + " run " + CHUTE_SOURCE_DIR + "/configs/quick-smooth-20.yaml --set integration.dt=0.001 -q -o " + out.string());
  INFO(r.output);
  CHECK(r.code == 3);
  CHECK(r.output.find("smaller integration.dt") != std::string::npos);
  const Result dump = shell("h5dump -a /parameters/run_status/status " + out.string());
  CHECK(dump.code == 0);
  CHECK(dump.output.find("numerical_failure") != std::string::npos);
}

TEST_CASE("cli: check prints the derived quantities: --help works for every subcommand", "[cli]") {
  const Result r = shell(kBinary + " check " + CHUTE_SOURCE_DIR + "/configs/paper-smooth-20.yaml");
  INFO(r.output);
  CHECK(r.code == 0);
  for (const char* piece : {"flow discs                 400", "bed discs                  38", "chute length L             501.6 m",
                            "overlap under own weight", "elastic collision time", "damping rate x dt          0.05", "memory", "output size"})
    CHECK(r.output.find(piece) != std::string::npos);
  for (const char* sub : {"", " run", " check"}) CHECK(shell(kBinary + sub + " --help").code == 0);
  const Result unknown = shell(kBinary + " rnu configs/quick-smooth-20.yaml");
  CHECK(unknown.code == 1);
  CHECK(unknown.output.find("unknown subcommand 'rnu'") != std::string::npos);
}

// The number after `label` in check's output (-1 when it is not there).
double number_after(const std::string& text, const std::string& label) {
  const auto at = text.find(label);
  return at == std::string::npos ? -1.0 : std::strtod(text.c_str() + at + label.size(), nullptr);
}

TEST_CASE("cli: check prints the damping ratio at rest - for Tsuji the same at every overlap and none without damping", "[cli]") {
  const fs::path scene = fs::path(CHUTE_SOURCE_DIR) / "configs/two-disc-collision.yaml";
  // Tsuji's damping and the Hertz spring's frequency both grow as xi^(1/4): zeta = alpha / (2 sqrt(3/2)),
  // also for these two discs without weight on them.
  for (const char* restitution : {"0.9", "0.3"}) {
    const Result tsuji = shell(kBinary + " check " + quoted(scene) + " --set contact.normal_law=hertz_tsuji --set contact.k_N=100" +
                               " --set contact.restitution=" + restitution);
    INFO(tsuji.output);
    REQUIRE(tsuji.code == 0);
    const double alpha = number_after(tsuji.output, "alpha = ");
    REQUIRE(alpha > 0);
    CHECK(number_after(tsuji.output, "damping ratio at rest      ") == Approx(alpha / (2 * std::sqrt(1.5))).epsilon(2e-3));
    CHECK(tsuji.output.find("hertz_tsuji: the same at every overlap") != std::string::npos);
  }
  const Result elastic = shell(kBinary + " check " + quoted(scene) + " --set effects.normal_damping=false");
  INFO(elastic.output);
  CHECK(elastic.output.find("damping ratio at rest      0 (no normal damping: elastic contacts)") != std::string::npos);
  CHECK(elastic.output.find("damping rate x dt          0 ") != std::string::npos);
  // The paper's law under the weight of a disc: 43, overdamped.
  const Result paper = shell(kBinary + " check " + quoted(fs::path(CHUTE_SOURCE_DIR) / "configs/paper-smooth-20.yaml"));
  CHECK(paper.output.find("damping ratio at rest      43 (contacts are overdamped)") != std::string::npos);
}

TEST_CASE("cli: check on a start file of several sizes prints their range", "[cli]") {
  const fs::path dir = fresh_dir("poly");
  write(dir / "discs.csv", "x,y,vx,vy,omega,radius,mass\n100,50,0,0,0,6,0.5\n130,50,0,0,0,10,1\n");
  const fs::path scene = write(dir / "poly.yaml",
                               "chute:\n  angle_deg: 0\n  length_R: 40\nbed:\n  type: none\ninitial:\n  kind: file\n"
                               "  file: discs.csv\nintegration:\n  dt: 1e-4\n  steps: 10\n");
  const Result r = shell(kBinary + " check " + scene.string());
  INFO(r.output);
  CHECK(r.code == 0);
  CHECK(r.output.find("flow discs                 2 (R = 6 .. 10 m, M = 0.5 .. 1 kg)") != std::string::npos);
  const Result uniform = shell(kBinary + " check " + CHUTE_SOURCE_DIR + "/configs/quick-smooth-20.yaml");
  CHECK(uniform.output.find("(R = 10 m, M = 1 kg)") != std::string::npos);
}

TEST_CASE("cli: -q prints nothing on success - without it the summary names status and output", "[cli]") {
  const fs::path dir = fresh_dir("quiet");
  const fs::path scene = write(dir / "small.yaml", kSmallScene);
  const Result quiet = shell(kBinary + " run " + scene.string() + " --set integration.steps=200 -q -o " +
                             (dir / "q.h5").string());
  CHECK(quiet.code == 0);
  CHECK(quiet.output.empty());
  CHECK(fs::file_size(dir / "q.h5") > 0);
  const Result loud = shell(kBinary + " run " + scene.string() + " --set integration.steps=200 -o " +
                            (dir / "l.h5").string());
  CHECK(loud.code == 0);
  CHECK(loud.output.rfind("completed: 200 steps", 0) == 0);
}

TEST_CASE("cli: on a terminal the progress line never shows a rate of no steps and ends before the summary", "[cli]") {
  // `script` runs the command on a pseudo-terminal, where the progress line is on.
  if (shell("command -v script").code != 0) {
    WARN("script (util-linux) missing: skipping the terminal check");
    return;
  }
  const fs::path dir = fresh_dir("progress");
  const fs::path out = dir / "p.h5";
  const Result r = shell("script -qec '" + kBinary + " run " + CHUTE_SOURCE_DIR +
                         "/configs/quick-smooth-20.yaml --set integration.end_time=30 -o " + out.string() +
                         "' /dev/null");
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("step ") != std::string::npos);  // the progress line was shown
  CHECK(r.output.find(" 0 steps/s") == std::string::npos);
  // The summary starts a line of its own, after the last rewrite of the progress line.
  CHECK(r.output.find("\ncompleted: ") != std::string::npos);
  CHECK(r.output.find("   completed: ") == std::string::npos);
}

TEST_CASE("cli: check warns beyond the measured stability limit and above the accuracy tolerance", "[cli]") {
  const std::string scene = std::string(CHUTE_SOURCE_DIR) + "/configs/paper-smooth-20.yaml";
  // Gear at the paper's dt: gamma_N dt = 1, far beyond the measured 0.0595.
  const Result gear = shell(kBinary + " check " + scene + " --set integration.dt=0.001");
  CHECK(gear.code == 0);
  CHECK(gear.output.find("beyond the measured stability limit 0.0595") != std::string::npos);
  // The config as shipped (Gear at 5e-5 s) and the split method at the paper's dt: no warning.
  CHECK(shell(kBinary + " check " + scene).output.find("warning") == std::string::npos);
  const Result split = shell(kBinary + " check " + scene +
                             " --set integration.integrator=verlet-exact-damping --set integration.dt=0.001");
  CHECK(split.output.find("warning") == std::string::npos);
  // A tolerance below the method's measured restitution error (0.07% at 251 steps) warns.
  const Result strict = shell(kBinary + " check " + scene +
                              " --set integration.integrator=verlet-exact-damping --set integration.dt=0.001 --tolerance 1e-4");
  CHECK(strict.output.find("expected restitution error") != std::string::npos);
  // The split method beyond its own limit (dt / t_c = 0.317): dt = 0.1 s.
  const Result far = shell(kBinary + " check " + scene +
                           " --set integration.integrator=verlet-exact-damping --set integration.dt=0.1");
  CHECK(far.output.find("beyond the measured stability limit") != std::string::npos);
  // velocity Verlet at 5e-4 s (gamma_N dt = 0.5): within its limit sampled, beyond it resolved.
  const std::string verlet = kBinary + " check " + scene + " --set integration.integrator=velocity-verlet" +
                             " --set integration.dt=5e-4";
  CHECK(shell(verlet).output.find("beyond the measured stability limit") == std::string::npos);
  const Result resolved = shell(verlet + " --set integration.contact_onset=resolved");
  CHECK(resolved.output.find("beyond the measured stability limit 0.37 of velocity-verlet with "
                             "integration.contact_onset resolved") != std::string::npos);
}

TEST_CASE("cli: -o empty is a usage error - an output that is one of the run's inputs is refused", "[cli]") {
  const fs::path dir = fresh_dir("inputs");
  const fs::path scene = write(dir / "small.yaml", kSmallScene);
  const std::string text = kSmallScene;
  const Result empty = shell(kBinary + " run " + scene.string() + " -o ''");
  CHECK(empty.code == 1);
  CHECK(empty.output.find("-o needs a file name") != std::string::npos);
  const Result onto_scene = shell(kBinary + " run " + scene.string() + " --overwrite -q -o " + scene.string());
  INFO(onto_scene.output);
  CHECK(onto_scene.code == 4);
  CHECK(onto_scene.output.find("is the scene file itself") != std::string::npos);
  std::ifstream in(scene);
  CHECK(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()) == text);
}

TEST_CASE("cli: a guard's advice names only remedies the scene can use", "[cli]") {
  const std::string quick = std::string(CHUTE_SOURCE_DIR) + "/configs/quick-smooth-20.yaml";
  const fs::path dir = fresh_dir("advice");
  const Result elastic = shell(kBinary + " run " + quick + " --set effects.normal_damping=false --set integration.dt=0.01 -q -o " +
                               (dir / "e.h5").string());
  INFO(elastic.output);
  CHECK(elastic.code == 3);
  CHECK(elastic.output.find("clamp_normal_force") == std::string::npos);
  CHECK(elastic.output.find("the contacts are elastic") != std::string::npos);
  CHECK(elastic.output.rfind("chute-sim: numerical failure", 0) == 0);  // one line, no blank line first
  const Result damped = shell(kBinary + " run " + quick + " --set integration.dt=0.001 -q -o " + (dir / "d.h5").string());
  INFO(damped.output);
  CHECK(damped.code == 3);
  CHECK(damped.output.find("effects.clamp_normal_force: true") != std::string::npos);
  CHECK(damped.output.find("gamma_N dt = 1;") != std::string::npos);
}

TEST_CASE("cli: no command writes over the run it reads - hard links and symlinks to it included", "[cli]") {
  const fs::path dir = fresh_dir("own-input");
  const fs::path run = short_run(dir);
  const std::string bytes = slurp(run);
  for (const std::string& command : writing_commands(run)) {
    const fs::path hard = dir / output_name(command, "hard"), soft = dir / output_name(command, "soft");
    fs::create_hard_link(run, hard);
    fs::create_symlink(run, soft);
    for (const fs::path& out : {hard, soft}) {
      const Result r = run_writing(command, out);
      INFO(command << " -o " << out);
      check_refused(r, out, "is the run it reads");
      CHECK(slurp(run) == bytes);
    }
    fs::remove(hard), fs::remove(soft);
  }
  // The run's own name, as cg and the text exports would be given it.
  for (const std::string& command : {writing_commands(run)[0], writing_commands(run)[3]}) {
    check_refused(run_writing(command, run), run, "is the run it reads");
    CHECK(slurp(run) == bytes);
  }
  // The sidecar's data file (X.xdmf.hdf5) a hard link to the run.
  fs::create_hard_link(run, dir / "side.xdmf.hdf5");
  check_refused(run_writing(writing_commands(run)[2], dir / "side.xdmf"), dir / "side.xdmf.hdf5", "is the run it reads");
  CHECK(slurp(run) == bytes);
  // A frame of render --png DIR a symlink to the run.
  fs::create_directory(dir / "png");
  fs::create_symlink(run, dir / "png/frame_00001.png");
  check_refused(shell("timeout -s KILL 120 " + kRender + " " + quoted(run) + " --png " + quoted(dir / "png") + " -q --width 400"),
                dir / "png/frame_00001.png", "is the run it reads");
  CHECK(slurp(run) == bytes);
  // run: its scene through a hard link, its initial.file through a symlink.
  const fs::path scene = dir / "small.yaml";
  fs::create_hard_link(scene, dir / "scene-link.h5");
  const std::string scene_text = slurp(scene);
  const Result onto_scene = shell(kBinary + " run " + quoted(scene) + " --overwrite -q -o " + quoted(dir / "scene-link.h5"));
  check_refused(onto_scene, dir / "scene-link.h5", "is the scene file itself");
  CHECK(slurp(scene) == scene_text);
  const fs::path from_file = write(dir / "from-file.yaml", "chute:\n  angle_deg: 20\n  length_R: 12\nbed:\n  type: smooth\n"
                                                            "initial:\n  kind: file\n  file: run.h5\nintegration:\n  dt: 5.0e-5\n"
                                                            "  steps: 100\neffects:\n  gravity: true\n");
  REQUIRE(shell(kBinary + " check " + quoted(from_file)).code == 0);
  fs::create_symlink(run, dir / "start-link.h5");
  const Result onto_start = shell(kBinary + " run " + quoted(from_file) + " --overwrite -q -o " + quoted(dir / "start-link.h5"));
  check_refused(onto_start, dir / "start-link.h5", "is the scene's initial.file");
  CHECK(slurp(run) == bytes);
}

TEST_CASE("cli: an output that is not a regular file is refused and left as it is - a device node and a FIFO", "[cli]") {
  const fs::path dir = fresh_dir("not-regular");
  const fs::path run = short_run(dir);
  const std::string bytes = slurp(run);
  const dev_t null_device = ::makedev(1, 3);
  auto check_node = [&](const fs::path& node) {
    const struct stat st = status_of(node);
    CHECK(S_ISCHR(st.st_mode));
    CHECK(st.st_rdev == null_device);
  };
  std::vector<std::string> commands = writing_commands(run);
  commands.push_back(kBinary + " run " + quoted(dir / "small.yaml") + " --set integration.steps=100 --overwrite -q -o OUT");
  int n = 0;
  for (const std::string& command : commands) {
    const std::string id = std::to_string(n++);
    const fs::path node = dir / output_name(command, "node" + id), fifo = dir / output_name(command, "fifo" + id),
                   folder = dir / output_name(command, "folder" + id);
    const bool as_root = ::mknod(node.c_str(), S_IFCHR | 0666, null_device) == 0;
    REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
    fs::create_directory(folder);
    INFO(command);
    if (as_root) {
      check_refused(run_writing(command, node), node, "is a character device, not a regular file");
      check_node(node);
    } else {
      WARN("mknod is not permitted here (not root): the device case is left out");
    }
    check_refused(run_writing(command, fifo), fifo, "is a FIFO (named pipe), not a regular file");
    CHECK(S_ISFIFO(status_of(fifo).st_mode));
    check_refused(run_writing(command, folder), folder, "is a directory, not a regular file");
    CHECK(fs::is_directory(folder));
    CHECK(fs::is_empty(folder));
  }
  // The sidecar's data file a device, then a FIFO.
  REQUIRE(::mknod((dir / "side.xdmf.hdf5").c_str(), S_IFCHR | 0666, null_device) == 0);
  check_refused(run_writing(writing_commands(run)[2], dir / "side.xdmf"), dir / "side.xdmf.hdf5", "is a character device");
  check_node(dir / "side.xdmf.hdf5");
  REQUIRE(::mkfifo((dir / "pipe.xdmf.hdf5").c_str(), 0644) == 0);
  check_refused(run_writing(writing_commands(run)[2], dir / "pipe.xdmf"), dir / "pipe.xdmf.hdf5", "is a FIFO");
  // A run whose sidecar's name is a FIFO completes with a warning, and the FIFO stays.
  REQUIRE(::mkfifo((dir / "piped.xdmf").c_str(), 0644) == 0);
  const Result piped = shell("timeout -s KILL 120 " + kBinary + " run " + quoted(dir / "small.yaml") +
                             " --set integration.steps=4000 -q -o " + quoted(dir / "piped.h5"));
  INFO(piped.output);
  CHECK(piped.code == 0);
  CHECK(piped.output.find("no XDMF sidecar for " + (dir / "piped.h5").string()) != std::string::npos);
  CHECK(piped.output.find("is a FIFO (named pipe), not a regular file") != std::string::npos);
  CHECK(S_ISFIFO(status_of(dir / "piped.xdmf").st_mode));
  // A frame of render --png DIR a device node: refused before any frame is written.
  fs::create_directory(dir / "png");
  REQUIRE(::mknod((dir / "png/frame_00002.png").c_str(), S_IFCHR | 0666, null_device) == 0);
  check_refused(shell("timeout -s KILL 120 " + kRender + " " + quoted(run) + " --png " + quoted(dir / "png") + " -q --width 400"),
                dir / "png/frame_00002.png", "is a character device");
  check_node(dir / "png/frame_00002.png");
  CHECK(names_in(dir / "png") == std::set<std::string>{"frame_00002.png"});
  // --png naming a device, a FIFO: not a folder.
  check_refused(shell("timeout -s KILL 120 " + kRender + " " + quoted(run) + " --png " + quoted(dir / "node0.out") + " -q"),
                dir / "node0.out", "is a character device, not a folder");
  check_node(dir / "node0.out");
  CHECK(slurp(run) == bytes);
}

TEST_CASE("cli: render --png into a folder of an earlier render leaves exactly the new frames and frames.json", "[cli][render]") {
  const fs::path dir = fresh_dir("png-again");
  const fs::path run = short_run(dir);
  const fs::path png = dir / "png";
  const std::string render = kRender + " " + quoted(run) + " --png " + quoted(png) + " -q --width 400";
  const Result all = shell(render);
  INFO(all.output);
  REQUIRE(all.code == 0);
  const std::set<std::string> three{"frame_00000.png", "frame_00001.png", "frame_00002.png", "frames.json"};
  REQUIRE(names_in(png) == three);
  write(png / "notes.txt", "mine");
  const Result fewer = shell(render + " --every 2");  // frames 0 and 2 of the run
  INFO(fewer.output);
  REQUIRE(fewer.code == 0);
  CHECK(names_in(png) == std::set<std::string>{"frame_00000.png", "frame_00001.png", "frames.json", "notes.txt"});
  CHECK(slurp(png / "notes.txt") == "mine");
  const std::string manifest = slurp(png / "frames.json");
  CHECK(manifest.find("\"frame\": 2") != std::string::npos);
  CHECK(manifest.find("frame_00002.png") == std::string::npos);
}

TEST_CASE("cli: the output bound check prints holds the file of a run with every observer on", "[cli]") {
  const fs::path dir = fresh_dir("bound");
  // kSmallScene with every group a run can write, each as often as a record can come.
  const fs::path scene = write(dir / "every-observer.yaml", std::string(kSmallScene) + R"(profiles:
  interval: 20
  average: 10
clusters:
  interval: 2000
  min_steps: 100
regime:
  detect_kink: true
  kink_after_time: 0.5
  steady_tolerance: 0.05
  steady_window: 0.5
coarse_grain:
  interval: 20
  average: 10
  steady_tolerance: 0.05
contacts:
  interval: 20
)");
  const Result check = shell(kBinary + " check " + quoted(scene));
  INFO(check.output);
  REQUIRE(check.code == 0);
  const std::string label = "output size (upper bound)";
  const std::size_t at = check.output.find(label);
  REQUIRE(at != std::string::npos);
  const std::string rest = check.output.substr(at + label.size());
  REQUIRE(rest.find(" MB") != std::string::npos);
  const double bound_bytes = std::stod(rest) * 1e6;

  const fs::path out = dir / "every-observer.h5";
  const Result run = shell(kBinary + " run " + quoted(scene) + " -q -o " + quoted(out));
  INFO(run.output);
  REQUIRE(run.code == 0);
  const Result listing = shell("h5dump -n " + quoted(out));
  for (const char* group : {"/particles/flow/position", "/observables/energy", "/observables/profiles",
                            "/observables/clusters", "/observables/regime", "/observables/coarse_grain/steady",
                            "/observables/contacts/normal_force"})
    CHECK(listing.output.find(std::string(" ") + group + "\n") != std::string::npos);
  const auto size = static_cast<double>(fs::file_size(out));
  INFO("file " << size << " B, printed bound " << bound_bytes << " B");
  CHECK(size <= bound_bytes);
}

TEST_CASE("cli: a CSV start file with an over-long line is refused naming the line - no row is ever dropped", "[cli]") {
  const fs::path dir = fresh_dir("long-line");
  const std::string header = "x,y,vx,vy,omega,radius,mass\n";
  const std::string rows_after = "160,50,0,0,0,10,1\n190,50,0,0,0,10,1\n";
  const fs::path scene = write(dir / "start.yaml",
                               "chute:\n  angle_deg: 0\n  length_R: 40\nbed:\n  type: none\ninitial:\n  kind: file\n"
                               "  file: discs.csv\nintegration:\n  dt: 1e-4\n  steps: 10\n");
  // A 4 MiB line (line 3): refused at once, without reading it whole.
  write(dir / "discs.csv", header + "100,50,0,0,0,10,1\n" + std::string(4 << 20, '7') + "\n" + rows_after);
  const Result refused = shell(kBinary + " check " + quoted(scene));
  INFO(refused.output);
  CHECK(refused.code == 2);
  CHECK(refused.output.find("discs.csv:3: the line is longer than 1 MiB") != std::string::npos);
  // A row padded to just under the limit is a row like any other: the rows after it are read.
  write(dir / "discs.csv", header + "100,50,0,0,0,10,1" + std::string(1000 * 1000, ' ') + "\n130,50,0,0,0,10,1\n" + rows_after);
  const Result read = shell(kBinary + " check " + quoted(scene));
  INFO(read.output);
  CHECK(read.code == 0);
  CHECK(read.output.find("flow discs                 4 ") != std::string::npos);
}

TEST_CASE("cli: an output that is a directory is named as one - and --overwrite is not offered", "[cli]") {
  const fs::path dir = fresh_dir("output-dir");
  const fs::path scene = write(dir / "small.yaml", kSmallScene);
  fs::create_directories(dir / "out");
  const fs::path run = dir / "run.h5";
  REQUIRE(shell(kBinary + " run -q " + quoted(scene) + " -o " + quoted(run)).code == 0);
  const std::vector<std::pair<std::string, int>> commands = {
      {kBinary + " run -q " + quoted(scene) + " -o " + quoted(dir / "out"), 4},
      {kBinary + " cg -q " + quoted(run) + " -o " + quoted(dir / "out"), 4},
      {kBinary + " export -q " + quoted(run) + " --format extxyz -o " + quoted(dir / "out"), 4}};
  for (const auto& [command, code] : commands) {
    const Result r = shell(command);
    INFO(command << "\n" << r.output);
    CHECK(r.code == code);
    CHECK(r.output.find((dir / "out").string() + " is a directory") != std::string::npos);
    CHECK(r.output.find("--overwrite") == std::string::npos);
    CHECK(fs::is_empty(dir / "out"));
  }
}
