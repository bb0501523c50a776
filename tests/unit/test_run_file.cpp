// Tests of the HDF5 output writer and read_discs_hdf5. HDF5 itself is not included here (only
// src/io may): files are inspected with /usr/bin/h5dump and /usr/bin/python3 + h5py.

#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "io/disc_reader.hpp"
#include "io/run_reader.hpp"
#include "io/run_writer.hpp"

#ifndef CHUTE_PYTHON
#define CHUTE_PYTHON "/usr/bin/python3"
#endif

namespace fs = std::filesystem;
using chute::DiscTable;
using chute::EnergySample;
using chute::FrameView;
using chute::IoError;
using chute::RunMetadata;
using chute::RunWriter;
using chute::StaticData;

namespace {

const char* const kH5dump = "/usr/bin/h5dump";

// A fresh directory per test, removed afterwards.
struct TempDir {
  fs::path path;
  TempDir() {
    std::random_device rd;
    const auto tag = std::to_string(::getpid()) + "_" + std::to_string(rd()) + std::to_string(rd());
    path = fs::temp_directory_path() / ("chute_hdf5_test_" + tag);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char ch : s) {
    if (ch == '\'') out += "'\\''";
    else out += ch;
  }
  return out + "'";
}

struct CommandResult {
  int status = -1;  // exit status, -1 if it did not exit normally
  std::string output;  // stdout and stderr
};

CommandResult run(const std::string& command) {
  CommandResult r;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  std::size_t got = 0;
  while ((got = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), got);
  const int raw = ::pclose(pipe);
  if (raw != -1 && WIFEXITED(raw)) r.status = WEXITSTATUS(raw);
  return r;
}

bool have_h5dump() {
  if (fs::exists(kH5dump)) return true;
  WARN("skipping: " << kH5dump << " not installed");
  return false;
}

bool have_h5py() {
  static const bool ok = run(std::string(CHUTE_PYTHON) + " -c 'import h5py'").status == 0;
  if (!ok) WARN("skipping: " << CHUTE_PYTHON << " cannot import h5py");
  return ok;
}

// Runs a Python script (written to `dir`) with the given arguments; returns its result.
CommandResult run_python(const TempDir& dir, const std::string& script, const std::vector<std::string>& args) {
  const std::string script_path = dir.file("check.py");
  {
    std::ofstream out(script_path);
    out << script;
  }
  std::string cmd = CHUTE_PYTHON;
  for (const std::string& word : {script_path}) cmd.append(" ").append(quote(word));
  for (const auto& a : args) cmd.append(" ").append(quote(a));
  return run(cmd);
}

RunMetadata sample_meta() {
  RunMetadata m;
  m.program_version = "chute-sim 0.1.0";
  m.scene_path = "scenes/test.yaml";
  m.scene_yaml_verbatim = "chute:\n  angle_deg: 25  # comment kept\n";
  m.scene_yaml_resolved = "chute:\n  angle_deg: 25\n  length_R: 50\n";
  m.overrides = {"chute.angle_deg=25", "seed=7"};
  m.integrator = "gear-3/16";
  m.effect_set = "normal=hertz+damping, clamp=off, friction=haff-werner, rotation=on";
  m.kernel = "kernel_test";
  m.dt = 0.001;
  m.chute_length = 12.5;
  m.angle_deg = 25;
  m.gravity = 9.81;
  m.created_utc = "2024-01-02T03:04:05Z";
  return m;
}

StaticData sample_static(std::size_t n, std::size_t nbed) {
  StaticData s;
  for (std::size_t i = 0; i < n; ++i) {
    s.flow_radius.push_back(0.5 + 0.01 * static_cast<double>(i));
    s.flow_mass.push_back(1.0 + static_cast<double>(i));
    s.flow_inertia.push_back(0.125 * (1.0 + static_cast<double>(i)));
  }
  for (std::size_t k = 0; k < nbed; ++k) {
    s.bed_x.push_back(0.25 + static_cast<double>(k));
    s.bed_y.push_back(-0.1 * static_cast<double>(k));
    s.bed_radius.push_back(0.33);
  }
  s.bed_type = "rough";
  return s;
}

// Energy sample k: every value exactly representable, total = 1.75 - 0.3125 k.
EnergySample sample_energy(int k) {
  EnergySample e;
  e.step = 10L * k;
  e.time = 0.01 * k;
  e.kinetic_translational = 1.5 + k;
  e.kinetic_rotational = 0.25;
  e.elastic = 0.125 * k;
  e.potential_gravity = -2.0 * k;
  e.dissipated_normal = 0.5 * k;
  e.dissipated_tangential = 0.0625 * k;
  return e;
}

// Per-disc frame arrays with values depending on the frame index f.
struct FrameData {
  std::vector<double> x, y, vx, vy, omega;
  std::vector<std::int32_t> image;
  FrameView view(long step, double time) const {
    FrameView v;
    v.step = step;
    v.time = time;
    v.n = x.size();
    v.x = x.data();
    v.y = y.data();
    v.image = image.data();
    v.vx = vx.data();
    v.vy = vy.data();
    v.omega = omega.data();
    return v;
  }
};

FrameData sample_frame(std::size_t n, int f) {
  FrameData d;
  for (std::size_t i = 0; i < n; ++i) {
    const double di = static_cast<double>(i);
    d.x.push_back(1.0 + di + 0.1 * f);
    d.y.push_back(2.0 + 0.5 * di - 0.01 * f);
    d.vx.push_back(0.3 * di + f);
    d.vy.push_back(-0.2 * di - f);
    d.omega.push_back(0.7 * di - 0.1 * f);
    d.image.push_back(static_cast<std::int32_t>(i) - f);
  }
  return d;
}

// Writes the standard test file: n discs, nbed bed discs, 5 energy samples, 2 frames.
void write_sample_file(const std::string& path, std::size_t n, std::size_t nbed, bool overwrite = false) {
  auto w = RunWriter::create(path, overwrite, sample_meta(), sample_static(n, nbed));
  for (int k = 0; k < 5; ++k) w->append_energy(sample_energy(k));
  for (int f = 0; f < 2; ++f) {
    const FrameData d = sample_frame(n, f);
    w->append_frame(d.view(100L * (f + 1), 0.1 * (f + 1)));
  }
  w->write_run_status(chute::RunStatus::completed, 200, "all steps done");
  w->close();
}

std::string dataspace_of(const std::string& file, const std::string& dataset) {
  const CommandResult r = run(std::string(kH5dump) + " -H -d " + quote(dataset) + " " + quote(file));
  INFO(r.output);
  REQUIRE(r.status == 0);
  const auto pos = r.output.find("DATASPACE");
  REQUIRE(pos != std::string::npos);
  return r.output.substr(pos, r.output.find('\n', pos) - pos);
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  FAIL("expected an IoError");
  return {};
}

}  // namespace

TEST_CASE("hdf5: written file reads back with read_discs_hdf5 and h5dump", "[hdf5]") {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  write_sample_file(path, 3, 2);

  const DiscTable t = chute::read_discs_hdf5(path);
  const FrameData last = sample_frame(3, 1);
  const StaticData s = sample_static(3, 2);
  CHECK(t.x == last.x);  // wrapped x, exactly as written
  CHECK(t.y == last.y);
  CHECK(t.vx == last.vx);
  CHECK(t.vy == last.vy);
  CHECK(t.omega == last.omega);
  CHECK(t.radius == s.flow_radius);
  CHECK(t.mass == s.flow_mass);

  if (!have_h5dump()) return;
  const CommandResult header = run(std::string(kH5dump) + " -H " + quote(path));
  INFO(header.output);
  REQUIRE(header.status == 0);
  for (const char* name : {"\"h5md\"", "\"particles\"", "\"flow\"", "\"bed\"", "\"observables\"", "\"energy\"",
                           "\"parameters\"", "\"run_status\"", "\"kinetic_translational\"", "\"total\"",
                           "\"moment_of_inertia\"", "\"scene_yaml\"", "\"scene_resolved_yaml\"", "\"overrides\""}) {
    CHECK(header.output.find(name) != std::string::npos);
  }

  CHECK(dataspace_of(path, "/particles/flow/position/value") == "DATASPACE  SIMPLE { ( 2, 3, 2 ) / ( H5S_UNLIMITED, 3, 2 ) }");
  CHECK(dataspace_of(path, "/particles/flow/position/step") == "DATASPACE  SIMPLE { ( 2 ) / ( H5S_UNLIMITED ) }");
  CHECK(dataspace_of(path, "/particles/flow/position/time") == "DATASPACE  SIMPLE { ( 2 ) / ( H5S_UNLIMITED ) }");
  CHECK(dataspace_of(path, "/particles/flow/image/value") == "DATASPACE  SIMPLE { ( 2, 3, 2 ) / ( H5S_UNLIMITED, 3, 2 ) }");
  CHECK(dataspace_of(path, "/particles/flow/velocity/value") == "DATASPACE  SIMPLE { ( 2, 3, 2 ) / ( H5S_UNLIMITED, 3, 2 ) }");
  CHECK(dataspace_of(path, "/particles/flow/velocity/step") == "DATASPACE  SIMPLE { ( 2 ) / ( H5S_UNLIMITED ) }");
  CHECK(dataspace_of(path, "/particles/flow/angular_velocity/value") == "DATASPACE  SIMPLE { ( 2, 3 ) / ( H5S_UNLIMITED, 3 ) }");
  CHECK(dataspace_of(path, "/particles/flow/radius") == "DATASPACE  SIMPLE { ( 3 ) / ( 3 ) }");
  CHECK(dataspace_of(path, "/particles/flow/mass") == "DATASPACE  SIMPLE { ( 3 ) / ( 3 ) }");
  CHECK(dataspace_of(path, "/particles/flow/moment_of_inertia") == "DATASPACE  SIMPLE { ( 3 ) / ( 3 ) }");
  CHECK(dataspace_of(path, "/particles/flow/box/edges") == "DATASPACE  SIMPLE { ( 2 ) / ( 2 ) }");
  CHECK(dataspace_of(path, "/particles/bed/position") == "DATASPACE  SIMPLE { ( 2, 2 ) / ( 2, 2 ) }");
  CHECK(dataspace_of(path, "/particles/bed/radius") == "DATASPACE  SIMPLE { ( 2 ) / ( 2 ) }");
  CHECK(dataspace_of(path, "/observables/energy/total/value") == "DATASPACE  SIMPLE { ( 5 ) / ( H5S_UNLIMITED ) }");
  CHECK(dataspace_of(path, "/observables/energy/elastic/step") == "DATASPACE  SIMPLE { ( 5 ) / ( H5S_UNLIMITED ) }");
  CHECK(dataspace_of(path, "/parameters/scene_yaml") == "DATASPACE  SCALAR");
  CHECK(dataspace_of(path, "/parameters/overrides") == "DATASPACE  SIMPLE { ( 2 ) / ( 2 ) }");

  // The total series is the sum of the components: 1.75 - 0.3125 k.
  const std::array<double, 5> totals = {1.75, 1.4375, 1.125, 0.8125, 0.5};
  for (int k = 0; k < 5; ++k) REQUIRE(sample_energy(k).total() == totals[k]);
  const CommandResult total = run(std::string(kH5dump) + " -d /observables/energy/total/value " + quote(path));
  INFO(total.output);
  REQUIRE(total.status == 0);
  CHECK(total.output.find("(0): 1.75, 1.4375, 1.125, 0.8125, 0.5") != std::string::npos);

  const CommandResult steps = run(std::string(kH5dump) + " -d /particles/flow/angular_velocity/step " + quote(path));
  INFO(steps.output);
  CHECK(steps.output.find("(0): 100, 200") != std::string::npos);

  const CommandResult image = run(std::string(kH5dump) + " -d /particles/flow/image/value " + quote(path));
  INFO(image.output);
  // Frame 1: image = i - 1, y column 0.
  CHECK(image.output.find("(1,0,0): -1, 0,") != std::string::npos);
  CHECK(image.output.find("(1,2,0): 1, 0") != std::string::npos);

  const CommandResult status = run(std::string(kH5dump) + " -A -g /parameters/run_status " + quote(path));
  INFO(status.output);
  CHECK(status.output.find("\"completed\"") != std::string::npos);
  CHECK(status.output.find("(0): 200") != std::string::npos);
  CHECK(status.output.find("\"all steps done\"") != std::string::npos);

  const CommandResult version = run(std::string(kH5dump) + " -A -g /h5md " + quote(path));
  INFO(version.output);
  CHECK(version.output.find("(0): 1, 1") != std::string::npos);
  CHECK(version.output.find("\"chute-sim 0.1.0\"") != std::string::npos);
}

TEST_CASE("hdf5: create refuses to overwrite unless asked", "[hdf5]") {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  write_sample_file(path, 3, 2);

  const std::string msg = message_of([&] { RunWriter::create(path, false, sample_meta(), sample_static(4, 1)); });
  CHECK(msg == "output file " + path + " exists; pass --overwrite to replace it");
  CHECK(chute::read_discs_hdf5(path).x.size() == 3);  // untouched

  write_sample_file(path, 4, 1, /*overwrite=*/true);
  const DiscTable t = chute::read_discs_hdf5(path);
  CHECK(t.x == sample_frame(4, 1).x);
  CHECK(t.mass == sample_static(4, 1).flow_mass);
}

TEST_CASE("hdf5: create in a nonexistent directory names the path", "[hdf5]") {
  TempDir dir;
  const std::string path = dir.file("no/such/dir/run.h5");
  const std::string msg = message_of([&] { RunWriter::create(path, false, sample_meta(), sample_static(3, 2)); });
  CHECK(msg.find(path) != std::string::npos);
  CHECK(msg.find("create") != std::string::npos);
  CHECK_FALSE(fs::exists(path));
}

// Runs `body` in a child process that then dies with _exit (no destructors, no HDF5 close),
// as a crashed run would; returns the child's exit status.
int in_crashing_child(const std::function<void()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    try {
      body();
    } catch (...) {
      ::_exit(2);
    }
    ::_exit(3);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_CASE("hdf5: a run that dies right after create leaves a readable file", "[hdf5]") {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  REQUIRE(in_crashing_child([&] { RunWriter::create(path, false, sample_meta(), sample_static(3, 2)).release(); }) == 3);
  if (have_h5dump()) {
    CHECK(run(std::string(kH5dump) + " " + quote(path) + " > /dev/null").status == 0);
    const CommandResult r = run(std::string(kH5dump) + " -d /parameters/scene_yaml " + quote(path));
    INFO(r.output);
    CHECK(r.status == 0);
    CHECK(r.output.find("angle_deg: 25  # comment kept") != std::string::npos);
    const CommandResult s = run(std::string(kH5dump) + " -A -g /parameters/run_status " + quote(path));
    INFO(s.output);
    CHECK(s.output.find("\"running\"") != std::string::npos);
    CHECK(dataspace_of(path, "/particles/bed/position") == "DATASPACE  SIMPLE { ( 2, 2 ) / ( 2, 2 ) }");
  }
  // No frame yet: read_discs_hdf5 says so.
  const std::string msg = message_of([&] { chute::read_discs_hdf5(path); });
  CHECK(msg.find("/particles/flow/position/value") != std::string::npos);
  CHECK(msg.find("no frames") != std::string::npos);
  CHECK(msg.find("(0, 3, 2)") != std::string::npos);

  // A frame followed by a flush survives the crash too.
  const std::string path2 = dir.file("run2.h5");
  REQUIRE(in_crashing_child([&] {
            auto w = RunWriter::create(path2, false, sample_meta(), sample_static(3, 2));
            const FrameData d = sample_frame(3, 1);
            w->append_frame(d.view(7, 0.007));
            w->write_run_status(chute::RunStatus::interrupted, 7, "signal");  // flushes
            w.release();
          }) == 3);
  const DiscTable t = chute::read_discs_hdf5(path2);
  CHECK(t.x == sample_frame(3, 1).x);
  CHECK(t.omega == sample_frame(3, 1).omega);
}

TEST_CASE("hdf5: close is idempotent: use after close throws", "[hdf5]") {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  auto w = RunWriter::create(path, false, sample_meta(), sample_static(3, 2));
  w->flush();
  w->close();
  w->close();
  CHECK_THROWS_AS(w->append_energy(sample_energy(0)), IoError);
  CHECK_THROWS_AS(w->append_frame(sample_frame(3, 0).view(1, 0.1)), IoError);
  CHECK_THROWS_AS(w->write_run_status(chute::RunStatus::completed, 1, ""), IoError);
  CHECK_THROWS_AS(w->flush(), IoError);
  w.reset();
}

TEST_CASE("hdf5: destructor without close leaves a complete file", "[hdf5]") {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  {
    auto w = RunWriter::create(path, false, sample_meta(), sample_static(2, 0));
    const FrameData d = sample_frame(2, 0);
    w->append_frame(d.view(5, 0.005));
  }
  const DiscTable t = chute::read_discs_hdf5(path);
  CHECK(t.x == sample_frame(2, 0).x);
  CHECK(t.omega == sample_frame(2, 0).omega);
}

TEST_CASE("hdf5: frame of the wrong size is rejected", "[hdf5]") {
  TempDir dir;
  auto w = RunWriter::create(dir.file("run.h5"), false, sample_meta(), sample_static(3, 2));
  const FrameData d = sample_frame(2, 0);
  CHECK_THROWS_AS(w->append_frame(d.view(1, 0.1)), std::invalid_argument);
}

TEST_CASE("hdf5: an empty bed (Nbed = 0) works", "[hdf5]") {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  write_sample_file(path, 3, 0);
  CHECK(chute::read_discs_hdf5(path).vx == sample_frame(3, 1).vx);
  if (have_h5dump()) {
    CHECK(dataspace_of(path, "/particles/bed/position") == "DATASPACE  SIMPLE { ( 0, 2 ) / ( 0, 2 ) }");
    CHECK(dataspace_of(path, "/particles/bed/radius") == "DATASPACE  SIMPLE { ( 0 ) / ( 0 ) }");
    CHECK(run(std::string(kH5dump) + " " + quote(path) + " > /dev/null").status == 0);
  }
  if (have_h5py()) {
    const CommandResult r = run_python(dir, R"PY(
import sys, h5py
with h5py.File(sys.argv[1], "r") as f:
    assert f["particles/bed/position"].shape == (0, 2), f["particles/bed/position"].shape
    assert f["particles/bed/position"][()].shape == (0, 2)
    assert f["particles/bed/radius"][()].shape == (0,)
    assert f["particles/bed"].attrs["bed_type"] == "rough"
print("ok")
)PY", {path});
    INFO(r.output);
    CHECK(r.status == 0);
  }
}

TEST_CASE("hdf5: h5py sees str attributes - UTF-8 string datasets - units - links and chunking", "[hdf5]") {
  if (!have_h5py()) return;
  TempDir dir;
  const std::string path = dir.file("run.h5");
  write_sample_file(path, 3, 2);
  // Chunk shapes for a single disc and for many discs.
  const std::string one = dir.file("one.h5");
  const std::string many = dir.file("many.h5");
  write_sample_file(one, 1, 0);
  write_sample_file(many, 100000, 0);
  {  // an empty override list
    RunMetadata m = sample_meta();
    m.overrides.clear();
    m.scene_yaml_verbatim = "title: \"d\xC3\xA9part\"\n";  // non-ASCII UTF-8
    auto w = RunWriter::create(dir.file("plain.h5"), false, m, sample_static(1, 1));
    w->close();
  }

  const CommandResult r = run_python(dir, R"PY(
import sys, h5py, numpy as np
path, one, many, plain = sys.argv[1:5]
with h5py.File(path, "r") as f:
    p = f["parameters"]
    for name in ["program_version", "integrator", "effect_set", "kernel", "scene_path",
                 "height_origin", "created_utc"]:
        assert isinstance(p.attrs[name], str), (name, type(p.attrs[name]))
    assert p.attrs["integrator"] == "gear-3/16"
    assert p.attrs["created_utc"] == "2024-01-02T03:04:05Z"
    assert p.attrs["dt_s"] == 0.001 and p.attrs["chute_length_m"] == 12.5
    assert p.attrs["angle_deg"] == 25 and p.attrs["gravity_m_s2"] == 9.81
    for name in ["scene_yaml", "scene_resolved_yaml", "overrides"]:
        assert h5py.check_string_dtype(p[name].dtype).encoding == "utf-8", name
    assert p["scene_yaml"].asstr()[()] == "chute:\n  angle_deg: 25  # comment kept\n"
    assert list(p["overrides"].asstr()[()]) == ["chute.angle_deg=25", "seed=7"]
    rs = p["run_status"].attrs
    assert rs["status"] == "completed" and rs["last_step"] == 200 and rs["message"] == "all steps done"
    assert rs["last_step"].dtype == np.int64

    h = f["h5md"]
    assert list(h.attrs["version"]) == [1, 1] and h.attrs["version"].dtype == np.int32
    assert h["author"].attrs["name"] == "chute-sim user"
    assert h["creator"].attrs["name"] == "chute-sim"
    assert h["creator"].attrs["version"] == "chute-sim 0.1.0"

    for box in [f["particles/flow/box"], f["particles/bed/box"]]:
        assert box.attrs["dimension"] == 2
        assert [str(b) for b in box.attrs["boundary"]] == ["periodic", "none"]
        assert list(box["edges"][()]) == [12.5, 0.0]
        assert box["edges"].attrs["unit"] == "m"
        assert isinstance(box["edges"].attrs["note"], str)

    flow = f["particles/flow"]
    units = {"position/value": "m", "position/time": "s", "velocity/value": "m/s",
             "angular_velocity/value": "rad/s", "radius": "m", "mass": "kg",
             "moment_of_inertia": "kg m^2"}
    for name, unit in units.items():
        assert flow[name].attrs["unit"] == unit, name
    assert f["particles/bed/position"].attrs["unit"] == "m"
    assert f["particles/bed/radius"].attrs["unit"] == "m"
    assert f["particles/bed"].attrs["bed_type"] == "rough"
    assert flow["image/value"].dtype == np.int32
    assert flow["position/step"].dtype == np.int64
    assert list(flow["position/step"][()]) == [100, 200]
    assert np.allclose(flow["position/time"][()], [0.1, 0.2])
    for el in ["image", "velocity", "angular_velocity"]:
        assert flow[el + "/step"] == flow["position/step"], el  # hard links: same object
        assert flow[el + "/time"] == flow["position/time"], el
    assert np.all(flow["image/value"][1, :, 1] == 0)
    assert list(flow["image/value"][1, :, 0]) == [-1, 0, 1]
    assert np.allclose(flow["moment_of_inertia"][()], [0.125, 0.25, 0.375])
    for name in ["position/value", "velocity/value", "image/value", "angular_velocity/value"]:
        d = flow[name]
        assert d.compression == "gzip" and d.compression_opts == 1 and d.shuffle, name
        assert d.maxshape[0] is None, name

    e = f["observables/energy"]
    names = ["kinetic_translational", "kinetic_rotational", "elastic", "potential_gravity",
             "dissipated_normal", "dissipated_tangential", "total"]
    assert sorted(e.keys()) == sorted(names)
    comps = sum(e[n]["value"][()] for n in names[:-1])
    assert np.array_equal(comps, e["total/value"][()])
    for n in names:
        g = e[n]
        assert isinstance(g.attrs["description"], str) and g.attrs["description"], n
        assert g["value"].attrs["unit"] == "J" and g["time"].attrs["unit"] == "s", n
        assert list(g["step"][()]) == [0, 10, 20, 30, 40], n
        assert g["value"].chunks == (1024,), n
    assert "normal damping" in e["dissipated_normal"].attrs["description"]

def chunk_bytes(d):
    return int(np.prod(d.chunks)) * d.dtype.itemsize
with h5py.File(one, "r") as f:
    d = f["particles/flow/position/value"]
    assert d.shape == (2, 1, 2) and d.chunks[0] >= 1 and d.chunks[1:] == (1, 2), d.chunks
with h5py.File(many, "r") as f:
    for name in ["position/value", "velocity/value", "image/value", "angular_velocity/value"]:
        d = f["particles/flow/" + name]
        assert d.chunks[0] == 1, (name, d.chunks)
        assert 256 * 1024 <= chunk_bytes(d) <= 1024 * 1024, (name, d.chunks)
    assert f["particles/flow/position/value"][1, 99999, 0] == 1.0 + 99999 + 0.1
    assert f["particles/bed/position"].shape == (0, 2)
with h5py.File(plain, "r") as f:
    assert f["parameters/overrides"].shape == (0,)
    assert list(f["parameters/overrides"].asstr()[()]) == []
    assert f["parameters/scene_yaml"].asstr()[()] == "title: \"d\u00e9part\"\n"
    assert f["parameters/run_status"].attrs["status"] == "running"
print("ok")
)PY", {path, one, many, dir.file("plain.h5")});
  INFO(r.output);
  CHECK(r.status == 0);
  CHECK(r.output.find("ok") != std::string::npos);
}

TEST_CASE("hdf5: read_discs_hdf5 on top-level datasets", "[hdf5]") {
  if (!have_h5py()) return;
  TempDir dir;
  const std::string full = dir.file("full.h5");
  const std::string minimal = dir.file("minimal.h5");
  const std::string bad_pos = dir.file("bad_pos.h5");
  const std::string bad_vel = dir.file("bad_vel.h5");
  const std::string no_mass = dir.file("no_mass.h5");
  const std::string as_group = dir.file("as_group.h5");
  const CommandResult r = run_python(dir, R"PY(
import sys, h5py, numpy as np
full, minimal, bad_pos, bad_vel, no_mass, as_group = sys.argv[1:7]
pos = np.array([[0.5, 1.0], [1.5, 2.0], [2.5, 3.25]])
with h5py.File(full, "w") as f:
    f["position"] = pos
    f["velocity"] = np.array([[0.1, -0.1], [0.2, -0.2], [0.3, -0.3]])
    f["angular_velocity"] = np.array([1.0, -2.0, 3.0])
    f["radius"] = np.array([0.5, 0.5, 0.25])
    f["mass"] = np.array([1, 2, 3], dtype=np.int32)   # integers convert
with h5py.File(minimal, "w") as f:
    f["position"] = pos.astype(np.float32)
    f["radius"] = np.array([0.5, 0.5, 0.25])
    f["mass"] = np.array([1.0, 1.0, 1.0])
with h5py.File(bad_pos, "w") as f:
    f["position"] = np.zeros((3, 3))
    f["radius"] = np.ones(3)
    f["mass"] = np.ones(3)
with h5py.File(bad_vel, "w") as f:
    f["position"] = pos
    f["velocity"] = np.zeros((2, 2))
    f["radius"] = np.ones(3)
    f["mass"] = np.ones(3)
with h5py.File(no_mass, "w") as f:
    f["position"] = pos
    f["radius"] = np.ones(3)
with h5py.File(as_group, "w") as f:
    f.create_group("position")
print("ok")
)PY", {full, minimal, bad_pos, bad_vel, no_mass, as_group});
  INFO(r.output);
  REQUIRE(r.status == 0);

  const DiscTable t = chute::read_discs_hdf5(full);
  CHECK(t.x == std::vector<double>{0.5, 1.5, 2.5});
  CHECK(t.y == std::vector<double>{1.0, 2.0, 3.25});
  CHECK(t.vx == std::vector<double>{0.1, 0.2, 0.3});
  CHECK(t.vy == std::vector<double>{-0.1, -0.2, -0.3});
  CHECK(t.omega == std::vector<double>{1.0, -2.0, 3.0});
  CHECK(t.radius == std::vector<double>{0.5, 0.5, 0.25});
  CHECK(t.mass == std::vector<double>{1.0, 2.0, 3.0});

  const DiscTable m = chute::read_discs_hdf5(minimal);
  CHECK(m.x == std::vector<double>{0.5, 1.5, 2.5});
  CHECK(m.y == std::vector<double>{1.0, 2.0, 3.25});
  CHECK(m.vx == std::vector<double>(3, 0.0));
  CHECK(m.vy == std::vector<double>(3, 0.0));
  CHECK(m.omega == std::vector<double>(3, 0.0));

  std::string msg = message_of([&] { chute::read_discs_hdf5(bad_pos); });
  CHECK(msg.find("position") != std::string::npos);
  CHECK(msg.find("(3, 3)") != std::string::npos);
  CHECK(msg.find("(N, 2)") != std::string::npos);

  msg = message_of([&] { chute::read_discs_hdf5(bad_vel); });
  CHECK(msg.find("velocity") != std::string::npos);
  CHECK(msg.find("(2, 2)") != std::string::npos);
  CHECK(msg.find("(3, 2)") != std::string::npos);

  msg = message_of([&] { chute::read_discs_hdf5(no_mass); });
  CHECK(msg.find("mass") != std::string::npos);
  CHECK(msg.find("missing") != std::string::npos);

  msg = message_of([&] { chute::read_discs_hdf5(as_group); });
  CHECK(msg.find("position is not a dataset") != std::string::npos);
}

TEST_CASE("hdf5: read_discs_hdf5 on missing and non-HDF5 files", "[hdf5]") {
  TempDir dir;
  const std::string missing = dir.file("missing.h5");
  std::string msg = message_of([&] { chute::read_discs_hdf5(missing); });
  CHECK(msg.find(missing) != std::string::npos);
  CHECK(msg.find("does not exist") != std::string::npos);

  const std::string text = dir.file("text.h5");
  std::ofstream(text) << "position,velocity\n";
  msg = message_of([&] { chute::read_discs_hdf5(text); });
  CHECK(msg.find(text) != std::string::npos);
  CHECK(msg.find("not an HDF5 file") != std::string::npos);
}
