// Faults lose nothing: a full disk, SIGINT/SIGTERM, SIGKILL at random moments and an unwritable
// output directory, each through the CLI binary (CHUTE_BINARY) like tests/system/test_cli.cpp. Every
// case asserts the documented exit code and what the output file holds afterwards (h5dump, and
// h5py for the values when /usr/bin/python3 has it).

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "support/child_process.hpp"
#include "support/run_series.hpp"
#include "support/shell_support.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using Result = chute::testing::ShellResult;
using chute::testing::shell;
using chute::testing::Child;
using chute::testing::quoted;
using chute::testing::slurp;
fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("faults", name); }

const std::string kBinary = CHUTE_BINARY;
const std::string kQuickScene = std::string(CHUTE_SOURCE_DIR) + "/configs/quick-smooth-20.yaml";
const std::string kRender = std::string(CHUTE_SOURCE_DIR) + "/scripts/tools/render";
constexpr long kQuickDiscs = 100;  // particles.count in quick-smooth-20.yaml
constexpr long kQuickEnergyInterval = 200;
constexpr long kQuickTrajectoryInterval = 2000;

bool wait_for_file(const fs::path& path, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!fs::exists(path)) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

// Dimensions of a dataset from `h5dump -H -d`, e.g. {23, 100, 2}; empty when h5dump fails.
std::vector<long> dims_of(const fs::path& file, const std::string& dataset) {
  const Result r = shell("h5dump -H -d " + dataset + " " + quoted(file));
  std::smatch m;
  static const std::regex space(R"re(DATASPACE\s+SIMPLE\s*\{\s*\(\s*([0-9, ]+)\))re");
  if (r.code != 0 || !std::regex_search(r.output, m, space)) return {};
  std::vector<long> dims;
  const std::string list = m[1];
  static const std::regex number("[0-9]+");
  for (auto it = std::sregex_iterator(list.begin(), list.end(), number); it != std::sregex_iterator(); ++it)
    dims.push_back(std::stol(it->str()));
  return dims;
}

// The "(0): value" of a scalar attribute from `h5dump -a`, quotes removed; empty on failure.
std::string attribute_of(const fs::path& file, const std::string& attribute) {
  const Result r = shell("h5dump -a " + attribute + " " + quoted(file));
  std::smatch m;
  static const std::regex value(R"re(\(0\):\s*"?([^"\n]*)"?)re");
  if (r.code != 0 || !std::regex_search(r.output, m, value)) return {};
  return m[1];
}

bool have_h5py() { return shell(std::string(CHUTE_PYTHON) + " -c 'import h5py'").code == 0; }

// Writes a checker that prints the number of trajectory frames after asserting that
// /particles/flow/position/value has >= 1 frame of `discs` finite positions, and that every
// other time series of the file is readable and finite.
fs::path write_h5py_checker(const fs::path& dir) {
  const fs::path script = dir / "check_values.py";
  std::ofstream(script) << R"(import sys
import h5py, numpy as np
path, discs = sys.argv[1], int(sys.argv[2])
with h5py.File(path, "r") as f:
    v = f["particles/flow/position/value"][()]
    assert v.ndim == 3 and v.shape[0] >= 1 and v.shape[1:] == (discs, 2), v.shape
    assert np.isfinite(v).all(), "non-finite positions"
    for name in ("particles/flow/velocity/value", "particles/flow/angular_velocity/value",
                 "observables/energy/total/value", "observables/energy/kinetic_translational/value"):
        d = f[name][()]
        assert np.isfinite(d).all(), name
    print(v.shape[0])
)";
  return script;
}

Result check_values(const fs::path& script, const fs::path& file, long discs) {
  return shell(std::string(CHUTE_PYTHON) + " " + quoted(script) + " " + quoted(file) + " " + std::to_string(discs));
}

// The one line chute-sim writes on an I/O failure names the output file.
void check_io_failure_message(const Result& r, const fs::path& out, const std::string& reason) {
  INFO(r.output);
  CHECK(r.output.find("chute-sim: I/O failure: HDF5 file '" + out.string() + "'") != std::string::npos);
  CHECK(r.output.find(reason) != std::string::npos);
  CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);  // one line, nothing else
}

// A command stopped by a full disk: exit 4 with the one-line message, and a file that opens
// (HDF5 truncates it to its end-of-allocation on close, sparse) and says io_failure.
void check_stopped_by_full_disk(const Result& r, const fs::path& out) {
  INFO(r.output);
  REQUIRE(r.signal == 0);
  REQUIRE(r.code == 4);
  check_io_failure_message(r, out, "No space left on device");
  REQUIRE(shell("h5dump -H " + quoted(out)).code == 0);
  CHECK(attribute_of(out, "/parameters/run_status/status") == "io_failure");
}

// The particle and energy groups of two runs are the same objects, shapes and bits
// (scripts/tools/h5same; its output names the first differences).
void check_same_physics(const fs::path& a, const fs::path& b) {
  const auto same = chute::testing::h5same(a, b, {"/particles", "/observables/energy"});
  INFO(same.output);
  CHECK(same.code == 0);
}

// A tmpfs of `kib` KiB at `dir`, unmounted on destruction; mounted() false when not permitted.
class SmallDisk {
 public:
  SmallDisk(const fs::path& dir, int kib) : dir_(dir) {
    fs::create_directories(dir_);
    const std::string options = "size=" + std::to_string(kib) + "k";
    mounted_ = ::geteuid() == 0 && ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, options.c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }

 private:
  fs::path dir_;
  bool mounted_ = false;
};

}  // namespace

TEST_CASE("faults: a full disk exits 4 naming the file - and the file keeps what was flushed", "[faults]") {
  const fs::path dir = fresh_dir("enospc");
  const SmallDisk disk(dir / "disk", 300);  // the header and first chunks take about 180 KB
  if (!disk.mounted()) {
    WARN("cannot mount a small tmpfs here (needs root and CAP_SYS_ADMIN): skipping the ENOSPC case");
    return;
  }
  const fs::path out = dir / "disk" / "full.h5";
  const Result r = shell("timeout -s KILL 60 " + kBinary + " run " + kQuickScene +
                         " --set output.trajectory_interval=100 --set output.flush_interval=1000 -q -o " +
                         quoted(out));
  check_stopped_by_full_disk(r, out);
  const long last_step = std::stol("0" + attribute_of(out, "/parameters/run_status/last_step"));
  CHECK(last_step > 0);
  const auto frames = dims_of(out, "/particles/flow/position/value");
  REQUIRE(frames.size() == 3);
  CHECK(frames[0] >= 1);
  if (!have_h5py()) {
    WARN("h5py missing for " CHUTE_PYTHON ": skipping the value checks");
    return;
  }
  const Result values = check_values(write_h5py_checker(dir), out, kQuickDiscs);
  INFO(values.output);
  CHECK(values.code == 0);
}

TEST_CASE("faults: cg onto a full disk exits 4 naming the file - every record before the failure reads back", "[faults][cg]") {
  const fs::path dir = fresh_dir("cg-enospc");
  const fs::path run = dir / "run.h5";
  // 201 frames of the quick scene (Haff-Werner: no springs, so cg can read its frames); their
  // fields take about 14 MB, 16 series of 512 KB chunks.
  const Result made = shell(kBinary + " run " + kQuickScene + " --set output.trajectory_interval=500 -q -o " + quoted(run));
  REQUIRE(made.code == 0);
  const SmallDisk disk(dir / "disk", 10 * 1024);
  if (!disk.mounted()) {
    WARN("cannot mount a small tmpfs here (needs root and CAP_SYS_ADMIN): skipping the cg ENOSPC case");
    return;
  }
  const fs::path out = dir / "disk" / "fields.h5";
  const Result r = shell("timeout -s KILL 60 " + kBinary + " cg " + quoted(run) + " -q -o " + quoted(out));
  check_stopped_by_full_disk(r, out);
  const auto records = dims_of(out, "/observables/coarse_grain/stress");
  REQUIRE(records.size() == 4);
  CHECK(records[0] >= 20);
  CHECK(records[0] < 201);
  // verify names any damaged row; only the record being written when the disk filled may be one.
  const Result v = shell(kBinary + " verify " + quoted(out));
  INFO(v.output);
  const std::string last_row = "row " + std::to_string(records[0] - 1) + " of";
  for (std::size_t at = v.output.find("row "); at != std::string::npos; at = v.output.find("row ", at + 1))
    CHECK(v.output.compare(at, last_row.size(), last_row) == 0);
}

namespace {

// Every file under `dir` with its bytes, by path relative to it.
std::map<std::string, std::string> contents_of(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    files[fs::relative(entry.path(), dir).string()] = entry.is_regular_file() ? slurp(entry.path()) : "(folder)";
  return files;
}

// render stopped by a full disk: exit 4 and one line naming the file it was writing.
void check_render_stopped_by_full_disk(const Result& r, const fs::path& file_prefix) {
  INFO(r.output);
  CHECK(r.code == 4);
  CHECK(r.output.rfind("render: ", 0) == 0);
  CHECK(r.output.find(file_prefix.string()) != std::string::npos);
  CHECK(r.output.find("No space left on device") != std::string::npos);
  CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
}

}  // namespace

TEST_CASE("faults: render onto a full disk exits 4 naming the file - no partial output and an earlier render kept", "[faults][render]") {
  const fs::path dir = fresh_dir("render-enospc");
  const fs::path run = dir / "run.h5";  // 51 frames of 100 discs
  REQUIRE(shell(kBinary + " run " + kQuickScene + " -q -o " + quoted(run)).code == 0);
  const SmallDisk disk(dir / "disk", 256);
  if (!disk.mounted()) {
    WARN("cannot mount a small tmpfs here (needs root and CAP_SYS_ADMIN): skipping the render ENOSPC case");
    return;
  }
  const fs::path png = dir / "disk" / "png";
  const std::string render = "timeout -s KILL 120 " + kRender + " " + quoted(run) + " -q ";
  const Result earlier = shell(render + "--png " + quoted(png) + " --every 49 --width 400");  // 2 small frames fit
  INFO(earlier.output);
  REQUIRE(earlier.code == 0);
  const auto kept = contents_of(dir / "disk");
  REQUIRE(kept.size() == 4);  // png, its 2 frames and frames.json

  // 51 large frames do not fit: the earlier render stays as it was, nothing of this one is left.
  check_render_stopped_by_full_disk(shell(render + "--png " + quoted(png) + " --width 1280"), png / "frame_");
  CHECK(contents_of(dir / "disk") == kept);
  check_render_stopped_by_full_disk(shell(render + "--png " + quoted(dir / "disk" / "fresh") + " --width 1280"),
                                    dir / "disk" / "fresh" / "frame_");
  CHECK(contents_of(dir / "disk") == kept);

  // With the disk filled up, one picture and a movie.
  shell("dd if=/dev/zero of=" + quoted(dir / "disk" / "filler") + " bs=4k");
  auto all = contents_of(dir / "disk");
  check_render_stopped_by_full_disk(shell(render + "--frame 2 --width 1280 -o " + quoted(dir / "disk" / "snap.png")),
                                    dir / "disk" / "snap.png");
  CHECK(contents_of(dir / "disk") == all);
  if (shell("command -v ffmpeg").code == 0) {
    check_render_stopped_by_full_disk(shell(render + "--width 400 -o " + quoted(dir / "disk" / "flow.mp4")),
                                      dir / "disk" / "flow.mp4");
    CHECK(contents_of(dir / "disk") == all);
  }
}

TEST_CASE("faults: a file size limit exits 4 naming the file - no crash and no hang", "[faults]") {
  const fs::path dir = fresh_dir("efbig");
  // SIGXFSZ ignored (inherited through exec), so write() returns EFBIG instead of killing.
  auto limited_run = [&](int kib, const fs::path& out) {
    return shell("timeout -s KILL 60 bash -c \"trap '' XFSZ; ulimit -f " + std::to_string(kib) + "; exec " +
                 kBinary + " run " + kQuickScene +
                 " --set output.trajectory_interval=100 --set output.flush_interval=1000 -q -o " + quoted(out) +
                 "\"");
  };
  SECTION("the limit would be reached while the run appends frames: the file stays whole and resumes") {
    const fs::path out = dir / "limited.h5";
    const Result r = limited_run(250, out);
    INFO(r.output);
    REQUIRE(r.signal == 0);
    REQUIRE(r.code == 4);
    check_io_failure_message(r, out, "file-size limit");
    REQUIRE(fs::exists(out));
    CHECK(fs::file_size(out) <= 250 * 1024);
    REQUIRE(shell("h5dump " + quoted(out) + " > /dev/null").code == 0);  // readable as it is, no h5clear
    CHECK(attribute_of(out, "/parameters/run_status/status") == "io_failure");
    CHECK(shell(kBinary + " verify " + quoted(out)).code == 0);
    // Without the limit, the resumed run writes what an uninterrupted run writes.
    const Result resume = shell("timeout -s KILL 60 " + kBinary + " run -q --resume " + quoted(out));
    INFO(resume.output);
    REQUIRE(resume.code == 0);
    const fs::path reference = dir / "reference.h5";
    REQUIRE(shell("timeout -s KILL 60 " + kBinary + " run " + kQuickScene +
                  " --set output.trajectory_interval=100 --set output.flush_interval=1000 -q -o " + quoted(reference))
                .code == 0);
    check_same_physics(out, reference);
  }
  SECTION("the limit is reached while the header is written: no half-written file is left") {
    const fs::path out = dir / "header.h5";
    const Result r = limited_run(20, out);
    INFO(r.output);
    REQUIRE(r.signal == 0);
    REQUIRE(r.code == 4);
    check_io_failure_message(r, out, "File too large");
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("faults: SIGINT and SIGTERM stop a run with exit 5 - every dataset readable", "[faults]") {
  const fs::path dir = fresh_dir("signal");
  const bool h5py = have_h5py();
  const fs::path checker = write_h5py_checker(dir);
  for (const int sig : {SIGINT, SIGTERM}) {
    const std::string name = sig == SIGINT ? "sigint" : "sigterm";
    INFO(name);
    const fs::path out = dir / (name + ".h5");
    const fs::path log = dir / (name + ".log");
    Child child({"run", kQuickScene, "--set", "integration.end_time=1000", "-o", out.string()}, log);
    REQUIRE(wait_for_file(out, 10s));
    std::this_thread::sleep_for(1s);
    child.signal(sig);
    const auto status = child.wait_for(5s);
    INFO(slurp(log));
    REQUIRE(status.has_value());  // stopped within 5 s of the signal
    REQUIRE(WIFEXITED(*status));
    CHECK(WEXITSTATUS(*status) == 5);
    CHECK(slurp(log).find("interrupted:") != std::string::npos);

    CHECK(shell("h5dump " + quoted(out) + " > /dev/null").code == 0);  // every dataset, all values
    CHECK(attribute_of(out, "/parameters/run_status/status") == "interrupted");
    const long last_step = std::stol("0" + attribute_of(out, "/parameters/run_status/last_step"));
    CHECK(last_step > 0);
    CHECK(last_step < 20'000'000);  // end_time / dt: far from done
    const auto frames = dims_of(out, "/particles/flow/position/value");
    REQUIRE(frames.size() == 3);
    CHECK(frames[0] >= 1);
    CHECK(std::abs(frames[0] - (last_step / kQuickTrajectoryInterval + 1)) <= 1);
    for (const char* energy : {"total", "kinetic_translational", "elastic", "dissipated_normal"}) {
      const auto samples = dims_of(out, std::string("/observables/energy/") + energy + "/value");
      INFO(energy << " last_step " << last_step);
      REQUIRE(samples.size() == 1);
      CHECK(std::abs(samples[0] - (last_step / kQuickEnergyInterval + 1)) <= 1);
    }
    if (h5py) {
      const Result values = check_values(checker, out, kQuickDiscs);
      INFO(values.output);
      CHECK(values.code == 0);
    }
  }
  if (!h5py) WARN("h5py missing for " CHUTE_PYTHON ": skipping the value checks");
}

TEST_CASE("faults: SIGKILL at random moments leaves a readable file with every flushed frame", "[faults]") {
  const fs::path dir = fresh_dir("sigkill");
  const bool h5py = have_h5py();
  if (!h5py) WARN("h5py missing for " CHUTE_PYTHON ": checking with h5dump only");
  const fs::path checker = write_h5py_checker(dir);
  std::mt19937 random(20240607);  // fixed: the same delays on every run
  std::uniform_int_distribution<int> delay_ms(200, 2000);
  for (int kill = 0; kill < 5; ++kill) {
    const auto delay = std::chrono::milliseconds(delay_ms(random));
    INFO("kill " << kill << " after " << delay.count() << " ms");
    const fs::path out = dir / ("killed-" + std::to_string(kill) + ".h5");
    Child child({"run", kQuickScene, "--set", "integration.end_time=1000", "-q", "-o", out.string()},
                dir / "killed.log");
    // The delay counts from the file's creation, not from the launch: on a loaded machine (ctest
    // -j2 beside other tests) a kill 200 ms after the launch may come before the file exists or
    // holds its first frame, which is not what this test is about.
    for (int waited = 0; !fs::exists(out) && waited < 3000; ++waited) std::this_thread::sleep_for(10ms);
    REQUIRE(fs::exists(out));
    std::this_thread::sleep_for(delay);
    child.signal(SIGKILL);
    const auto status = child.wait_for(5s);
    REQUIRE(status.has_value());
    REQUIRE(WIFSIGNALED(*status));
    CHECK(WTERMSIG(*status) == SIGKILL);

    REQUIRE(fs::exists(out));
    shell("h5clear -s " + quoted(out));  // fails when there is no status flag to clear: fine
    const Result dump = shell("h5dump -H " + quoted(out));
    INFO(dump.output.substr(0, 2000));
    REQUIRE(dump.code == 0);
    CHECK(attribute_of(out, "/parameters/run_status/status") == "running");  // never finished
    const auto frames = dims_of(out, "/particles/flow/position/value");
    REQUIRE(frames.size() == 3);
    CHECK(frames[0] >= 1);
    if (h5py) {
      const Result values = check_values(checker, out, kQuickDiscs);
      INFO(values.output);
      CHECK(values.code == 0);
    }
  }
}

TEST_CASE("faults: an output directory that cannot be written exits 4 naming the file", "[faults]") {
  const fs::path dir = fresh_dir("unwritable");
  std::vector<fs::path> outputs;
  if (::geteuid() == 0) {
    // root writes through chmod 500: use places no permission bit governs.
    std::ofstream(dir / "plain-file") << "not a directory";
    outputs.push_back(dir / "plain-file" / "out.h5");  // ENOTDIR
    outputs.push_back("/proc/chute-faults-" + std::to_string(::getpid()) + ".h5");  // proc refuses new files
  } else {
    fs::create_directories(dir / "read-only");
    ::chmod((dir / "read-only").c_str(), 0500);
    outputs.push_back(dir / "read-only" / "out.h5");
  }
  for (const fs::path& out : outputs) {
    const Result r = shell("timeout -s KILL 60 " + kBinary + " run " + kQuickScene + " -q -o " + quoted(out));
    INFO(out << ":\n" << r.output);
    CHECK(r.signal == 0);
    CHECK(r.code == 4);
    CHECK(r.output.find("chute-sim: I/O failure: HDF5 file '" + out.string() + "'") != std::string::npos);
    CHECK(r.output.find("cannot create the output file") != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  ::chmod((dir / "read-only").c_str(), 0700);
}

namespace {

// The paper's smooth-bed scene, short, with frames every 1000 steps and a checkpoint every 4000
// (about 3 MB of output): the scene the fault reports were made with.
std::string paper_scene_args(double end_time) {
  return std::string(CHUTE_SOURCE_DIR) + "/configs/paper-smooth-20.yaml --set integration.end_time=" +
         std::to_string(end_time) + " --set output.trajectory_interval=1000 --set output.flush_interval=4000";
}

// Byte-for-byte equality of two files.
bool same_bytes(const fs::path& a, const fs::path& b) { return slurp(a) == slurp(b); }

// Flips 4 bytes in the middle of the stored chunk of `dataset` that holds frame `frame`.
Result damage_chunk(const fs::path& file, const std::string& dataset, int frame) {
  return shell(std::string(CHUTE_PYTHON) + " -c \"import h5py\nwith h5py.File('" + file.string() +
               "', 'r') as f:\n    d = f['" + dataset + "']\n    c = d.id.get_chunk_info_by_coord((" +
               std::to_string(frame) + ",) + (0,) * (d.ndim - 1))\nwith open('" + file.string() +
               "', 'r+b') as g:\n    g.seek(c.byte_offset + c.size // 2)\n    b = g.read(4)\n    g.seek(c.byte_offset + "
               "c.size // 2)\n    g.write(bytes(x ^ 0xFF for x in b))\n\"");
}

// A run of the quick scene stopped by SIGTERM after its first checkpoints (exit 5).
fs::path interrupted_run(const fs::path& dir, const std::string& name) {
  const fs::path out = dir / (name + ".h5");
  Child child({"run", kQuickScene, "--set", "integration.end_time=1000", "--set", "output.trajectory_interval=100",
               "--set", "output.flush_interval=1000", "-o", out.string()},
              dir / (name + ".log"));
  REQUIRE(wait_for_file(out, 10s));
  std::this_thread::sleep_for(800ms);
  child.signal(SIGTERM);
  const auto status = child.wait_for(10s);
  REQUIRE(status.has_value());
  REQUIRE(WEXITSTATUS(*status) == 5);
  return out;
}

}  // namespace

TEST_CASE("faults: a second run --overwrite on a run in progress is refused - the first completes intact",
          "[faults]") {
  const fs::path dir = fresh_dir("concurrent");
  const fs::path out = dir / "run.h5";
  Child first({"run", kQuickScene, "--set", "integration.end_time=150", "-o", out.string()}, dir / "first.log");
  REQUIRE(wait_for_file(out, 10s));
  std::this_thread::sleep_for(300ms);
  const Result second = shell(kBinary + " run " + kQuickScene + " --overwrite -q -o " + quoted(out));
  INFO(second.output);
  CHECK(second.code == 4);
  CHECK(second.output.find("being written by another process") != std::string::npos);
  const auto status = first.wait_for(120s);
  INFO(slurp(dir / "first.log"));
  REQUIRE(status.has_value());
  CHECK(WEXITSTATUS(*status) == 0);
  CHECK(shell("h5dump " + quoted(out) + " > /dev/null").code == 0);
  CHECK(attribute_of(out, "/parameters/run_status/status") == "completed");
  CHECK(shell(kBinary + " verify " + quoted(out)).code == 0);
  // No file of the refused run is left beside it.
  for (const auto& entry : fs::directory_iterator(dir)) CHECK(entry.path().filename().string().rfind(".run.h5", 0) != 0);
}

TEST_CASE("faults: the output's folder removed during a run ends in exit 4 - never a false success", "[faults]") {
  const fs::path dir = fresh_dir("removed");
  fs::create_directories(dir / "gone");
  const fs::path out = dir / "gone" / "out.h5";
  Child child({"run", kQuickScene, "--set", "integration.end_time=1000", "--set", "output.flush_interval=1000",
               "-o", out.string()},
              dir / "run.log");
  REQUIRE(wait_for_file(out, 10s));
  std::this_thread::sleep_for(300ms);
  fs::remove_all(dir / "gone");
  const auto status = child.wait_for(30s);
  const std::string log = slurp(dir / "run.log");
  INFO(log);
  REQUIRE(status.has_value());
  CHECK(WEXITSTATUS(*status) == 4);
  CHECK(log.find("removed or replaced") != std::string::npos);
  CHECK(log.find("completed") == std::string::npos);
}

TEST_CASE("faults: after a full disk a resume gives the uninterrupted run's data - on a disk still full it changes "
          "nothing",
          "[faults]") {
  const fs::path dir = fresh_dir("resume-full");
  const SmallDisk disk(dir / "disk", 3 * 1024);
  if (!disk.mounted()) {
    WARN("cannot mount a small tmpfs here (needs root and CAP_SYS_ADMIN): skipping the full-disk resume");
    return;
  }
  const fs::path full = dir / "disk" / "s.h5";
  const Result first = shell("timeout -s KILL 120 " + kBinary + " run " + paper_scene_args(25) + " -q -o " + quoted(full));
  INFO(first.output);
  REQUIRE(first.code == 4);
  REQUIRE(attribute_of(full, "/parameters/run_status/status") == "io_failure");
  // A resume while the disk is still full fails and leaves the file exactly as it was.
  const fs::path before = dir / "before.h5";
  fs::copy_file(full, before);
  const Result still_full = shell("timeout -s KILL 120 " + kBinary + " run -q --resume " + quoted(full));
  INFO(still_full.output);
  CHECK(still_full.code == 4);
  CHECK(same_bytes(full, before));
  // With room, the resumed run writes what an uninterrupted run writes.
  const fs::path resumed = dir / "resumed.h5", reference = dir / "reference.h5";
  fs::copy_file(before, resumed);
  const Result resume = shell("timeout -s KILL 120 " + kBinary + " run -q --resume " + quoted(resumed));
  INFO(resume.output);
  REQUIRE(resume.code == 0);
  REQUIRE(shell("timeout -s KILL 120 " + kBinary + " run " + paper_scene_args(25) + " -q -o " + quoted(reference)).code ==
          0);
  check_same_physics(resumed, reference);
  CHECK(shell(kBinary + " verify " + quoted(resumed)).code == 0);
}

TEST_CASE("faults: a resume refuses a stored scene edited after its checkpoints - naming the key", "[faults]") {
  if (!have_h5py()) {
    WARN("h5py missing for " CHUTE_PYTHON ": skipping the edited-scene case");
    return;
  }
  const fs::path dir = fresh_dir("edited");
  const fs::path out = interrupted_run(dir, "edited");
  const Result edit = shell(std::string(CHUTE_PYTHON) + " -c \"import h5py\nwith h5py.File('" + out.string() +
                            "', 'r+') as f:\n    t = f['parameters/scene_resolved_yaml'].asstr()[()]\n    assert "
                            "'gamma_S: 300' in t\n    del f['parameters/scene_resolved_yaml']\n    "
                            "f['parameters/scene_resolved_yaml'] = t.replace('gamma_S: 300', 'gamma_S: 301')\n\"");
  INFO(edit.output);
  REQUIRE(edit.code == 0);
  const Result r = shell(kBinary + " run -q --resume " + quoted(out));
  INFO(r.output);
  CHECK(r.code == 4);
  CHECK(r.output.find("contact.gamma_S: 300 -> gamma_S: 301") != std::string::npos);
  CHECK(attribute_of(out, "/parameters/run_status/status") == "interrupted");
}

TEST_CASE("faults: a damaged trajectory chunk is named by verify - and a resume never builds on it", "[faults]") {
  if (!have_h5py()) {
    WARN("h5py missing for " CHUTE_PYTHON ": skipping the damaged-chunk case");
    return;
  }
  const fs::path dir = fresh_dir("damaged");
  const fs::path out = interrupted_run(dir, "damaged");
  CHECK(shell(kBinary + " verify " + quoted(out)).code == 0);
  REQUIRE(damage_chunk(out, "particles/flow/velocity/value", 2).code == 0);
  const Result verify = shell(kBinary + " verify " + quoted(out));
  INFO(verify.output);
  CHECK(verify.code == 4);
  CHECK(verify.output.find("row 2 of /particles/flow/velocity/value") != std::string::npos);
  const fs::path before = dir / "before.h5";
  fs::copy_file(out, before);
  const Result resume = shell(kBinary + " run -q --resume " + quoted(out));
  INFO(resume.output);
  CHECK(resume.code == 4);  // frame 2 comes before every checkpoint
  CHECK(resume.output.find("row 2 of /particles/flow/velocity/value") != std::string::npos);
  CHECK(same_bytes(out, before));
}

namespace {

// Makes every time series of `file`, with the status's last step, claim 10^9 rows: h5py resizes
// the datasets without writing a row.
void claim_unwritten_rows(const fs::path& file) {
  const Result resized = shell(std::string(CHUTE_PYTHON) + " -c \"import h5py, sys\nwith h5py.File(sys.argv[1], 'r+') as f:"
                               "\n    f.visititems(lambda n, o: o.resize(10**9, axis=0) if isinstance(o, "
                               "h5py.Dataset) and o.maxshape and o.maxshape[0] is None else None)\n    "
                               "f['parameters/run_status'].attrs['last_step'] = 10**9 * 2000\n\" " + quoted(file));
  INFO(resized.output);
  REQUIRE(resized.code == 0);
  REQUIRE(dims_of(file, "/particles/flow/position/value") == std::vector<long>{1000000000, kQuickDiscs, 2});
}

// A finished run of the quick scene (51 frames, 501 energy rows) claiming 10^9 rows.
fs::path run_claiming_unwritten_rows(const fs::path& dir) {
  const fs::path out = dir / "lies.h5";
  REQUIRE(shell(kBinary + " run " + kQuickScene + " -q -o " + quoted(out)).code == 0);
  claim_unwritten_rows(out);
  return out;
}

// Runs `command`, which must end well within `limit` (a hang guard, not a performance bound).
Result ends_in_time(const std::string& command, std::chrono::seconds limit = 20s) {
  const auto start = std::chrono::steady_clock::now();
  const Result r = shell("timeout -s KILL 120 " + command);
  const auto took = std::chrono::steady_clock::now() - start;
  INFO(command << "\n" << r.output);
  CHECK(r.signal == 0);
  CHECK(took < limit);
  return r;
}

// How often `needle` occurs in the file at `path`.
long occurrences(const fs::path& path, const std::string& needle) {
  const std::string text = slurp(path);
  long count = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++count;
  return count;
}

}  // namespace

TEST_CASE("faults: a file whose series claim 10^9 unwritten rows - every command is bounded by what is written",
          "[faults]") {
  if (!have_h5py()) {
    WARN("h5py missing for " CHUTE_PYTHON ": skipping the resized-series case");
    return;
  }
  const fs::path dir = fresh_dir("claimed-rows");
  const fs::path lies = run_claiming_unwritten_rows(dir);
  constexpr long kWrittenFrames = 51;
  SECTION("verify names the unwritten rows with the rows claimed and written") {
    const Result r = ends_in_time(kBinary + " verify " + quoted(lies));
    CHECK(r.code == 4);
    CHECK(r.output.find("rows 51-999999999 of /particles/flow/position/value (it claims 1000000000 rows, its written "
                        "chunks hold 51)") != std::string::npos);
  }
  SECTION("the text exports hold the written frames only") {
    const Result xyz = ends_in_time(kBinary + " export " + quoted(lies) + " --format extxyz -o " + quoted(dir / "t.extxyz"));
    CHECK(xyz.code == 0);
    CHECK(occurrences(dir / "t.extxyz", "Lattice=") == kWrittenFrames);
    CHECK(occurrences(dir / "t.extxyz", " step=100000\n") == 1);  // the last written frame, never a zero row after it
    const Result dump = ends_in_time(kBinary + " export " + quoted(lies) + " --format lammps-dump -o " + quoted(dir / "t.dump"));
    CHECK(dump.code == 0);
    CHECK(occurrences(dir / "t.dump", "ITEM: TIMESTEP\n") == kWrittenFrames);
  }
  SECTION("the XDMF sidecar and cg describe the written frames only") {
    const Result xdmf = ends_in_time(kBinary + " export " + quoted(lies) + " --xdmf");
    CHECK(xdmf.code == 0);
    CHECK(xdmf.output.find(": 51 frames of 100 flowing") != std::string::npos);
    CHECK(occurrences(dir / "lies.xdmf", "<Information Name=\"step\"") == kWrittenFrames);
    const Result cg = ends_in_time(kBinary + " cg " + quoted(lies) + " -o " + quoted(dir / "fields.h5"));
    CHECK(cg.code == 0);
    CHECK(cg.output.find("from 51 frames") != std::string::npos);
  }
  SECTION("render draws the written frames only") {
    const Result r = ends_in_time(std::string(CHUTE_SOURCE_DIR) + "/scripts/tools/render " + quoted(lies) + " --png " +
                                  quoted(dir / "png") + " --width 240 --every 50");
    CHECK(r.code == 0);
    CHECK(r.output.find("wrote 2 frames") != std::string::npos);  // frames 0 and 50 of 51
  }
  SECTION("a resume says at once that the run completed") {
    const Result r = ends_in_time(kBinary + " run -q --resume " + quoted(lies));
    CHECK(r.code == 1);
    CHECK(r.output.find("already completed") != std::string::npos);
  }
  SECTION("a run started from such a file starts from its last written frame") {
    const fs::path sound = dir / "sound.h5", resized = dir / "resized.h5";
    REQUIRE(shell(kBinary + " run " + kQuickScene + " -q -o " + quoted(sound)).code == 0);
    fs::copy_file(sound, resized);
    claim_unwritten_rows(resized);
    auto next_of = [](const fs::path& start) { return fs::path(start.string() + ".next.h5"); };
    for (const fs::path& start : {sound, resized}) {
      const Result r = ends_in_time(kBinary + " run " + kQuickScene + " --set initial.kind=file --set initial.file=" +
                                    quoted(start) + " --set integration.end_time=0.001 -q -o " + quoted(next_of(start)));
      CHECK(r.code == 0);
    }
    CHECK(chute::testing::h5same(next_of(sound), next_of(resized), {"/particles/flow/position/value"}).code == 0);
  }
  SECTION("an interrupted run claiming them is not resumed and stays as it is") {
    const fs::path stopped = interrupted_run(dir, "stopped");
    claim_unwritten_rows(stopped);
    const fs::path before = dir / "stopped-before.h5";
    fs::copy_file(stopped, before);
    const Result r = ends_in_time(kBinary + " run -q --resume " + quoted(stopped));
    CHECK(r.code == 4);
    CHECK(r.output.find("claims 1000000000 rows (its written chunks hold ") != std::string::npos);
    CHECK(r.output.find("its scene writes: the file was altered after the run") != std::string::npos);
    CHECK(same_bytes(stopped, before));
  }
}

TEST_CASE("faults: an output that cannot be created on a full disk leaves no hidden partial file", "[faults]") {
  const fs::path dir = fresh_dir("create-full");
  const SmallDisk disk(dir / "disk", 64);
  if (!disk.mounted()) {
    WARN("cannot mount a small tmpfs here (needs root and CAP_SYS_ADMIN): skipping the full-disk creation case");
    return;
  }
  // The disk filled to the last byte, then with 4 and 16 KiB left: the file cannot be created, or
  // its header cannot be flushed.
  const fs::path fill = dir / "disk" / "fill";
  {
    std::ofstream out(fill, std::ios::binary);
    const std::string block(1024, 'x');
    while (out.write(block.data(), static_cast<std::streamsize>(block.size())) && out.flush()) {
    }
  }
  const auto full_size = fs::file_size(fill);
  for (const std::uintmax_t room : {0, 4 * 1024, 16 * 1024}) {
    fs::resize_file(fill, full_size - room);
    const fs::path out = dir / "disk" / "s.h5";
    const Result r = shell("timeout -s KILL 60 " + kBinary + " run " + kQuickScene + " -q -o " + quoted(out));
    INFO(room << " bytes left:\n" << r.output);
    CHECK(r.code == 4);
    CHECK(r.output.find("No space left on device") != std::string::npos);
    for (const auto& entry : fs::directory_iterator(dir / "disk")) CHECK(entry.path() == fill);
    fs::remove(out);
  }
}

TEST_CASE("faults: a run --overwrite killed after it took the name leaves no sidecar of the run it replaced",
          "[faults]") {
  const fs::path dir = fresh_dir("stale-sidecar");
  const fs::path out = dir / "run.h5";
  REQUIRE(shell(kBinary + " run " + kQuickScene + " -q -o " + quoted(out)).code == 0);
  REQUIRE(fs::exists(dir / "run.xdmf"));
  REQUIRE(fs::exists(dir / "run.xdmf.hdf5"));
  struct stat before{};
  REQUIRE(::stat(out.c_str(), &before) == 0);
  Child child({"run", kQuickScene, "--set", "integration.end_time=1000", "--overwrite", "-q", "-o", out.string()},
              dir / "second.log");
  auto replaced = [&] {
    struct stat now{};
    return ::stat(out.c_str(), &now) == 0 && now.st_ino != before.st_ino;
  };
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (!replaced() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
  REQUIRE(replaced());
  std::this_thread::sleep_for(300ms);
  child.signal(SIGKILL);
  const auto status = child.wait_for(5s);
  REQUIRE(status.has_value());
  REQUIRE(WIFSIGNALED(*status));
  CHECK_FALSE(fs::exists(dir / "run.xdmf"));
  CHECK_FALSE(fs::exists(dir / "run.xdmf.hdf5"));
}
