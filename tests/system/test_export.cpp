// Looking at a run, end to end through the CLI binary (CHUTE_BINARY) and the render tool, each read
// back by a reader that is not ours: the XDMF sidecar by libxdmf3 (Debian's python3-xdmf) and, in
// the slow label, by ParaView's own Xdmf3 reader (pvpython); the extended XYZ and LAMMPS exports by
// ASE (python3-ase); the rendered pictures against the discs of the file (h5py). The helpers are in
// tests/support/*.py. A run killed with SIGKILL exports and renders up to its last complete frame.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "support/child_process.hpp"
#include "support/shell_support.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using Result = chute::testing::ShellResult;
using chute::testing::shell;
using chute::testing::Child;
using chute::testing::quoted;
using chute::testing::slurp;
fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("export", name); }

const std::string kBinary = CHUTE_BINARY;
const std::string kPython = CHUTE_PYTHON;
const std::string kSource = CHUTE_SOURCE_DIR;
const std::string kQuickScene = kSource + "/configs/quick-smooth-20.yaml";  // 100 discs, 19 bed discs, 51 frames
const std::string kRender = kSource + "/scripts/tools/render";
const std::string kSupport = kSource + "/tests/support/";

Result python(const std::string& script, const std::string& args) { return shell(kPython + " " + kSupport + script + " " + args); }

// The quick scene with clusters on (a cluster frame with every trajectory frame): 51 frames, and
// clusters from about t = 0.3 s.
Result run_quick(const fs::path& out, const std::string& extra = "") {
  return shell(kBinary + " run " + kQuickScene + " --set clusters.interval=2000 -q -o " + quoted(out) + " " + extra);
}

bool no_traceback(const Result& r) { return r.output.find("Traceback") == std::string::npos; }

// The number in "wrote X: N frames" of an export's summary, -1 when there is none.
long frames_written(const std::string& output) {
  std::smatch m;
  return std::regex_search(output, m, std::regex(R"(: (\d+) frames)")) ? std::stol(m[1]) : -1;
}

}  // namespace

TEST_CASE("export: a run writes its XDMF sidecar and libxdmf3 reads back the HDF5 values", "[export][xdmf]") {
  const fs::path dir = fresh_dir("sidecar");
  const Result run = run_quick(dir / "run.h5");
  INFO(run.output);
  REQUIRE(run.code == 0);
  CHECK(run.output.empty());  // -q: the sidecar says nothing when it succeeds
  REQUIRE(fs::exists(dir / "run.xdmf"));
  REQUIRE(fs::exists(dir / "run.xdmf.hdf5"));
  // References, not data: the text is a few KB per frame, the derived file far smaller than the run's.
  CHECK(fs::file_size(dir / "run.xdmf") < 51 * 4000);
  CHECK(fs::file_size(dir / "run.xdmf.hdf5") < fs::file_size(dir / "run.h5") / 4);
  const std::string xml = slurp(dir / "run.xdmf");
  CHECK(xml.find("run.h5:/particles/flow/position/value|50 0 0:1 1 1:1 100 2:51 100 2") != std::string::npos);
  CHECK(xml.find("GeometryType=\"XY\"") != std::string::npos);
  const Result check = python("xdmf_check.py", quoted(dir / "run.xdmf") + " " + quoted(dir / "run.h5"));
  INFO(check.output);
  if (check.code == 77) {
    WARN("python3-xdmf has no candidate on this system: libxdmf3 check skipped");
    return;
  }
  REQUIRE(check.code == 0);  // 3: python3-xdmf missing although installable: scripts/install-deps.sh
  CHECK(check.output.find("read 51 frames (t = 0 .. 5 s) of 100 points and 19 bed points") != std::string::npos);
  CHECK(check.output.find("and cluster ids") != std::string::npos);
}

TEST_CASE("export: the xdmf option writes the sidecar of an existing file and never changes the file", "[export][xdmf]") {
  const fs::path dir = fresh_dir("rewrite");
  REQUIRE(run_quick(dir / "run.h5").code == 0);
  fs::remove(dir / "run.xdmf");
  fs::remove(dir / "run.xdmf.hdf5");
  const std::string before = slurp(dir / "run.h5");
  const Result again = shell(kBinary + " export " + quoted(dir / "run.h5") + " --xdmf");
  INFO(again.output);
  REQUIRE(again.code == 0);
  CHECK(again.output.find("run.xdmf: 51 frames of 100 flowing and 19 bed discs, with cluster ids") != std::string::npos);
  CHECK(slurp(dir / "run.h5") == before);
  // Elsewhere: the references are relative to the sidecar's folder.
  fs::create_directories(dir / "views");
  const Result elsewhere = shell(kBinary + " export " + quoted(dir / "run.h5") + " --xdmf -q -o " + quoted(dir / "views/look.xdmf"));
  INFO(elsewhere.output);
  REQUIRE(elsewhere.code == 0);
  CHECK(elsewhere.output.empty());
  CHECK(slurp(dir / "views/look.xdmf").find("../run.h5:/particles/flow/velocity/value|") != std::string::npos);
  const Result check = python("xdmf_check.py", quoted(dir / "views/look.xdmf") + " " + quoted(dir / "run.h5"));
  INFO(check.output);
  if (check.code != 77) CHECK(check.code == 0);
  CHECK(slurp(dir / "run.h5") == before);
}

TEST_CASE("export: a run without trajectories writes no sidecar and removes an older one of its name", "[export][xdmf]") {
  const fs::path dir = fresh_dir("no-frames");
  REQUIRE(run_quick(dir / "run.h5").code == 0);
  REQUIRE(fs::exists(dir / "run.xdmf"));
  const Result bare = run_quick(dir / "run.h5", "--overwrite --set output.trajectory_interval=0 --set clusters.interval=0");
  INFO(bare.output);
  REQUIRE(bare.code == 0);
  CHECK_FALSE(fs::exists(dir / "run.xdmf"));
  CHECK_FALSE(fs::exists(dir / "run.xdmf.hdf5"));
  const Result none = shell(kBinary + " export " + quoted(dir / "run.h5") + " --xdmf");
  CHECK(none.code == 1);
  CHECK(none.output.find("holds no complete trajectory frame") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "run.xdmf"));
  const Result render = shell(kRender + " " + quoted(dir / "run.h5") + " --png " + quoted(dir / "png"));
  CHECK(render.code == 1);
  CHECK(render.output.find("holds no complete trajectory frame") != std::string::npos);
  CHECK(no_traceback(render));
}

TEST_CASE("export: a sidecar that cannot be written is a warning and the run keeps its exit code and file", "[export][xdmf]") {
  const fs::path dir = fresh_dir("in-the-way");
  { std::ofstream(dir / "run.xdmf") << "my own notes\n"; }
  const Result run = run_quick(dir / "run.h5");
  INFO(run.output);
  CHECK(run.code == 0);
  CHECK(run.output.find("chute-sim: warning: no XDMF sidecar for") != std::string::npos);
  CHECK(run.output.find("is not a chute-sim XDMF sidecar") != std::string::npos);
  CHECK(slurp(dir / "run.xdmf") == "my own notes\n");  // never replaced
  CHECK_FALSE(fs::exists(dir / "run.xdmf.hdf5"));
  const Result status = shell("h5dump -a /parameters/run_status/status " + quoted(dir / "run.h5"));
  CHECK(status.output.find("\"completed\"") != std::string::npos);
  // -o puts it elsewhere.
  const Result moved = shell(kBinary + " export " + quoted(dir / "run.h5") + " --xdmf -o " + quoted(dir / "run-view.xdmf"));
  CHECK(moved.code == 0);
  CHECK(fs::exists(dir / "run-view.xdmf.hdf5"));
}

TEST_CASE("export: extended XYZ and LAMMPS dump read back by ASE equal the HDF5 file", "[export][extxyz]") {
  const fs::path dir = fresh_dir("extxyz");
  REQUIRE(run_quick(dir / "run.h5").code == 0);
  const Result xyz = shell(kBinary + " export " + quoted(dir / "run.h5") + " --format extxyz -o " + quoted(dir / "run.extxyz"));
  INFO(xyz.output);
  REQUIRE(xyz.code == 0);
  CHECK(frames_written(xyz.output) == 51);
  const Result check = python("extxyz_check.py", "extxyz " + quoted(dir / "run.extxyz") + " " + quoted(dir / "run.h5"));
  INFO(check.output);
  REQUIRE(check.code == 0);
  CHECK(check.output.find("ASE read 51 frames of 100 + 19 particles") != std::string::npos);

  const Result dump = shell(kBinary + " export " + quoted(dir / "run.h5") + " --format lammps-dump -q");
  INFO(dump.output);
  REQUIRE(dump.code == 0);
  REQUIRE(fs::exists(dir / "run.lammpstrj"));  // the default name, beside the run
  const Result check_dump = python("extxyz_check.py", "lammps-dump " + quoted(dir / "run.lammpstrj") + " " + quoted(dir / "run.h5"));
  INFO(check_dump.output);
  CHECK(check_dump.code == 0);

  // An existing output is kept unless --overwrite.
  const Result again = shell(kBinary + " export " + quoted(dir / "run.h5") + " --format extxyz -o " + quoted(dir / "run.extxyz"));
  CHECK(again.code == 1);
  CHECK(again.output.find("--overwrite") != std::string::npos);
  const Result usage = shell(kBinary + " export " + quoted(dir / "run.h5"));
  CHECK(usage.code == 1);
  CHECK(usage.output.find("say what to write") != std::string::npos);
}

TEST_CASE("export: render and export say what is wrong with a bad file and exit 2 or 4 without a traceback", "[export][render]") {
  const fs::path dir = fresh_dir("bad-files");
  REQUIRE(run_quick(dir / "run.h5").code == 0);
  { std::ofstream(dir / "notes.h5") << "not HDF5 at all\n"; }
  const Result make = shell(kPython + " -c \"import h5py, shutil; h5py.File('" + (dir / "other.h5").string() +
                            "', 'w')['x'] = [1, 2]; shutil.copy('" + (dir / "run.h5").string() + "', '" +
                            (dir / "partial.h5").string() + "'); f = h5py.File('" + (dir / "partial.h5").string() +
                            "', 'a'); del f['particles/flow/velocity']\"");
  INFO(make.output);
  REQUIRE(make.code == 0);
  struct Case {
    const char* file;
    int code;
    const char* says;
  };
  for (const Case& c : {Case{"missing.h5", 4, "does not exist"}, Case{"notes.h5", 4, "not an HDF5 file"},
                        Case{"other.h5", 2, "not a chute-sim run"}, Case{"partial.h5", 2, "/particles/flow/velocity/value"}}) {
    const std::string file = quoted(dir / c.file);
    for (const std::string& command : {kBinary + " export " + file + " --xdmf", kBinary + " export " + file + " --format extxyz -o " + quoted(dir / "x.extxyz")}) {
      const Result r = shell(command);
      INFO(command << "\n" << r.output);
      CHECK(r.code == c.code);
      CHECK(r.output.find(c.says) != std::string::npos);
    }
    for (const std::string& args : {" --png " + quoted(dir / "png"), " --frame 1 -o " + quoted(dir / "one.png"), " -o " + quoted(dir / "flow.mp4")}) {
      const Result r = shell(kRender + " " + file + args);
      INFO("render " << file << args << "\n" << r.output);
      CHECK(r.code == c.code);
      CHECK(r.output.rfind("render: ", 0) == 0);  // the message, first thing on stderr
      CHECK(no_traceback(r));
    }
  }
  const std::string missing = shell(kRender + " " + quoted(dir / "missing.h5") + " --png x").output;
  CHECK(missing.find("no such file") != std::string::npos);
  const std::string partial = shell(kRender + " " + quoted(dir / "partial.h5") + " --png x").output;
  CHECK(partial.find("particles/flow/velocity/value") != std::string::npos);
  const Result usage = shell(kRender + " " + quoted(dir / "run.h5"));
  CHECK(usage.code == 1);
  CHECK(no_traceback(usage));
  const Result late = shell(kRender + " " + quoted(dir / "run.h5") + " --frame 99 -o " + quoted(dir / "late.png"));
  CHECK(late.code == 1);
  CHECK(late.output.find("no frame at t = 99 s: the frames run from 0 to 5 s") != std::string::npos);
}

TEST_CASE("render: two frames of a short run show the discs to scale with speed colours and cluster rims", "[render]") {
  const fs::path dir = fresh_dir("render");
  REQUIRE(run_quick(dir / "run.h5").code == 0);
  // Frames 0 (no cluster yet) and 49 (every disc in a cluster).
  const Result render = shell(kRender + " " + quoted(dir / "run.h5") + " --png " + quoted(dir / "png") + " --every 49 --width 800");
  INFO(render.output);
  REQUIRE(render.code == 0);
  CHECK(render.output.find("render [##############################] 2/2 frames") != std::string::npos);
  CHECK(render.output.find("wrote 2 frames to") != std::string::npos);
  REQUIRE(fs::exists(dir / "png/frame_00000.png"));
  REQUIRE(fs::exists(dir / "png/frame_00001.png"));
  CHECK_FALSE(fs::exists(dir / "png/frame_00002.png"));
  CHECK(slurp(dir / "png/frame_00000.png") != slurp(dir / "png/frame_00001.png"));
  const Result check = python("render_check.py", quoted(dir / "png") + " " + quoted(dir / "run.h5"));
  INFO(check.output);
  REQUIRE(check.code == 0);
  CHECK(check.output.find("frame 0, t = 0 s") != std::string::npos);
  CHECK(check.output.find("frame 49, t = 4.9 s") != std::string::npos);
  CHECK(check.output.find("0 cluster members, 0 rim pixels") != std::string::npos);

  // One snapshot at a simulated time: the nearest frame.
  const Result snap = shell(kRender + " " + quoted(dir / "run.h5") + " --frame 2.52 -o " + quoted(dir / "snap.png") + " --width 640");
  INFO(snap.output);
  CHECK(snap.code == 0);
  CHECK(snap.output.find("frame 25 at t = 2.5 s") != std::string::npos);
  CHECK(slurp(dir / "snap.png").substr(1, 3) == "PNG");
}

TEST_CASE("render: a movie through ffmpeg has every frame and without ffmpeg the frames come as PNG", "[render]") {
  const fs::path dir = fresh_dir("movie");
  REQUIRE(run_quick(dir / "run.h5").code == 0);
  if (shell("command -v ffmpeg").code == 0) {
    const Result movie = shell(kRender + " " + quoted(dir / "run.h5") + " -o " + quoted(dir / "flow.mp4") + " --width 480 -q");
    INFO(movie.output);
    REQUIRE(movie.code == 0);
    CHECK(movie.output.empty());
    REQUIRE(fs::exists(dir / "flow.mp4"));
    const Result probe = shell("ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames,codec_name "
                               "-of default=nw=1 " + quoted(dir / "flow.mp4"));
    INFO(probe.output);
    CHECK(probe.output.find("codec_name=h264") != std::string::npos);
    CHECK(probe.output.find("nb_read_frames=51") != std::string::npos);
  } else {
    FAIL("ffmpeg is missing: scripts/install-deps.sh installs it");
  }
  const Result fallback = shell(kRender + " " + quoted(dir / "run.h5") + " -o " + quoted(dir / "flow2.mp4") + " --every 10 --width 400 --ffmpeg /nonexistent/ffmpeg");
  INFO(fallback.output);
  CHECK(fallback.code == 0);
  CHECK(fallback.output.find("render: ffmpeg not found") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "flow2.mp4"));
  CHECK(fs::exists(dir / "flow2-frames/frame_00005.png"));  // frames 0, 10, ..., 50
  CHECK_FALSE(fs::exists(dir / "flow2-frames/frame_00006.png"));
}

TEST_CASE("export: a run killed with SIGKILL exports and renders up to its last complete frame", "[export][xdmf][render]") {
  const fs::path dir = fresh_dir("killed");
  const fs::path out = dir / "killed.h5";
  // A flush every 4000 steps, a frame every 2000: about a hundred frames a second.
  Child child({"run", kQuickScene, "--set", "integration.end_time=1000", "--set", "output.flush_interval=4000", "-q", "-o", out.string()},
              dir / "killed.log");
  for (int waited = 0; !fs::exists(out) && waited < 1000; ++waited) std::this_thread::sleep_for(10ms);
  REQUIRE(fs::exists(out));
  std::this_thread::sleep_for(700ms);
  child.signal(SIGKILL);
  const auto status = child.wait_for(5s);
  REQUIRE(status.has_value());
  REQUIRE(WIFSIGNALED(*status));
  CHECK_FALSE(fs::exists(dir / "killed.xdmf"));  // a killed run never reached its close

  const Result xdmf = shell(kBinary + " export " + quoted(out) + " --xdmf");
  INFO(xdmf.output);
  REQUIRE(xdmf.code == 0);
  const long frames = frames_written(xdmf.output);
  CHECK(frames >= 2);
  const Result check = python("xdmf_check.py", quoted(dir / "killed.xdmf") + " " + quoted(out));  // counts the complete frames itself
  INFO(check.output);
  if (check.code != 77) CHECK(check.code == 0);
  CHECK(check.output.find("read " + std::to_string(frames) + " frames") != std::string::npos);

  const Result xyz = shell(kBinary + " export " + quoted(out) + " --format extxyz -q");
  REQUIRE(xyz.code == 0);
  const Result check_xyz = python("extxyz_check.py", "extxyz " + quoted(dir / "killed.extxyz") + " " + quoted(out));
  INFO(check_xyz.output);
  CHECK(check_xyz.code == 0);
  CHECK(check_xyz.output.find("ASE read " + std::to_string(frames) + " frames") != std::string::npos);

  // The first and the last complete frame, drawn from what the file holds.
  const Result render = shell(kRender + " " + quoted(out) + " --png " + quoted(dir / "png") + " --width 480 -q --every " +
                              std::to_string(std::max(frames - 1, 1L)));
  INFO(render.output);
  REQUIRE(render.code == 0);
  const Result pictures = python("render_check.py", quoted(dir / "png") + " " + quoted(out));
  INFO(pictures.output);
  CHECK(pictures.code == 0);
  CHECK(pictures.output.find("(frame " + std::to_string(frames - 1) + ",") != std::string::npos);
}

TEST_CASE("export: ParaView's own Xdmf3 reader opens the sidecar in the slow label", "[slow][.][export][xdmf]") {
  if (shell("command -v pvpython").code != 0) {
    WARN("pvpython missing (optional: apt-get install paraview python3-paraview): ParaView check skipped");
    return;
  }
  const fs::path dir = fresh_dir("paraview");
  REQUIRE(run_quick(dir / "run.h5").code == 0);
  const Result values = shell(kPython + " -c \"import h5py; f = h5py.File('" + (dir / "run.h5").string() +
                              "'); p = f['particles/flow/position/value']; v = f['particles/flow/velocity/value']; "
                              "print(p.shape[0], p.shape[1], f['particles/bed/radius'].shape[0], "
                              "repr(float(f['particles/flow/position/time'][-1])), repr(float(p[-1, 0, 0])), "
                              "repr(float(p[-1, 0, 1])), repr(float(v[-1, 0, 0])))\"");
  REQUIRE(values.code == 0);
  std::string args = values.output;
  args.erase(args.find_last_not_of(" \n") + 1);
  const Result pv = shell("pvpython --force-offscreen-rendering " + kSupport + "paraview_check.py " + quoted(dir / "run.xdmf") + " " + args);
  INFO(pv.output);
  CHECK(pv.code == 0);
  CHECK(pv.output.find("read 51 time steps (last t = 5 s): 100 flow points") != std::string::npos);
}
