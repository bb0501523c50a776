// A bad start (a start file's discs, a lattice out of double precision, a time step too small to
// compute with) and a bad file (a FIFO, a directory, a NUL byte) are refused before any work:
// SceneError (exit 2) naming the key, the disc or the line, the value and the valid range, or
// IoError (exit 4) for a file that is not a regular file. Never a run that trips a guard, never
// a hang.

#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/errors.hpp"
#include "scene/scene_loader.hpp"
#include "setup/bed.hpp"
#include "setup/initial_state.hpp"
#include "support/shell_support.hpp"

using namespace chute;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("start", name); }

const std::string kBinary = CHUTE_BINARY;

fs::path write(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// A chute of L = 400 m (R = 10 m) with the scene's bed, starting from `file`.
Scene file_scene(BedType bed, const fs::path& file) {
  Scene s;
  s.chute.length_R = 40;
  s.bed.type = bed;
  s.initial.kind = InitialKind::file;
  s.initial.file = file.string();
  s.integration.steps = 10;
  return s;
}

// The SceneError message of the scene's start, or "" when it builds.
std::string start_error(const Scene& s) {
  try {
    initial_discs(s, build_chute(s));
  } catch (const SceneError& e) {
    CHECK(e.key() == "initial.file");
    return e.what();
  }
  return {};
}

// The scene "chute: ... integration: ..." with one start row, as a file.
fs::path scene_with_start(const fs::path& dir, const std::string& bed, const std::string& csv) {
  write(dir / "start.csv", csv);
  return write(dir / "scene.yaml", "chute:\n  angle_deg: 20\n  length_R: 40\nbed:\n  type: " + bed +
                                       "\ninitial:\n  kind: file\n  file: start.csv\nintegration:\n  dt: 1e-4\n"
                                       "  steps: 20\neffects:\n  gravity: true\n");
}

bool have_h5py() { return chute::testing::shell(std::string(CHUTE_PYTHON) + " -c 'import h5py'").code == 0; }

}  // namespace

TEST_CASE("start file: NaN or infinite velocities and spins are refused naming the disc", "[start]") {
  const fs::path dir = fresh_dir("nonfinite");
  const fs::path csv = dir / "discs.csv";
  Scene s = file_scene(BedType::smooth, csv);
  write(csv, "x,y,vx,vy,omega\n100,50,0,0,0\n200,50,nan,0,0\n");
  CHECK_THAT(start_error(s), Contains("discs.csv: disc 1 has vx = nan; valid: a finite number"));
  write(csv, "x,y,vx,vy,omega\n100,50,0,-inf,0\n");
  CHECK_THAT(start_error(s), Contains("disc 0 has vy = -inf; valid: a finite number"));
  write(csv, "x,y,vx,vy,omega\n100,50,0,0,0\n200,50,0,0,inf\n");
  CHECK_THAT(start_error(s), Contains("disc 1 has omega = inf; valid: a finite number"));
  // Finite but with a kinetic energy no double holds: the energy series would be infinite.
  write(csv, "x,y,vx\n100,50,1e200\n");
  CHECK_THAT(start_error(s), Contains("disc 0 has a kinetic energy beyond a double"));
  write(csv, "x,y,vx,vy,omega\n100,50,3,-2,0.5\n");
  CHECK(start_error(s).empty());

  // The same from an HDF5 start (io/disc_reader reads it; setup checks what it returns), through
  // the command line: exit 2 before any output exists.
  if (!have_h5py()) {
    WARN("h5py missing: the HDF5 start is not checked");
    return;
  }
  const fs::path h5 = dir / "start.h5";
  const auto made = chute::testing::shell(std::string(CHUTE_PYTHON) + " -c \"import h5py, numpy as np\n"
                                          "with h5py.File('" + h5.string() + "', 'w') as f:\n"
                                          "  f['position'] = np.array([[100.0, 50.0], [200.0, 50.0]])\n"
                                          "  f['velocity'] = np.array([[0.0, 0.0], [np.nan, 0.0]])\n"
                                          "  f['angular_velocity'] = np.array([0.0, np.inf])\n"
                                          "  f['radius'] = np.array([10.0, 10.0])\n"
                                          "  f['mass'] = np.array([1.0, 1.0])\n\"");
  REQUIRE(made.code == 0);
  const fs::path scene = write(dir / "h5.yaml", "chute:\n  angle_deg: 20\n  length_R: 40\nbed:\n  type: smooth\n"
                                                "initial:\n  kind: file\n  file: start.h5\nintegration:\n"
                                                "  dt: 1e-4\n  steps: 20\n");
  const auto r = chute::testing::shell(kBinary + " run " + scene.string() + " -q -o " + (dir / "out.h5").string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("start.h5: disc 1 has vx = nan; valid: a finite number"));
  CHECK_FALSE(fs::exists(dir / "out.h5"));
}

TEST_CASE("start file: discs below or inside the bed are refused for every bed type but none", "[start]") {
  const fs::path dir = fresh_dir("bed");
  const fs::path csv = dir / "discs.csv";
  auto error_with = [&](BedType bed, const std::string& rows, double max_overlap = 1.0) {
    Scene s = file_scene(bed, csv);
    s.guards.max_overlap = max_overlap;
    write(csv, "x,y,radius\n" + rows);
    return start_error(s);
  };
  // A centre below the bed's centre line is under the bed (the below-bed guard's rule).
  for (const BedType bed : {BedType::smooth, BedType::rough, BedType::flat})
    CHECK_THAT(error_with(bed, "100,-0.5,10\n"),
               Contains("disc 0 at y = -0.5 m is below the bed's centre line; valid: y >= 0 with bed.type " +
                        to_string(bed)));
  CHECK(error_with(BedType::none, "100,-0.5,10\n").empty());  // a free box has no bed
  // Smooth bed discs (R_S = 6.6 m) every 13.2 m from x = 0: a disc centred 5 m above the first
  // overlaps it by 11.6 m, 1.76 of the bed disc's radius.
  CHECK_THAT(error_with(BedType::smooth, "0,5,10\n"),
             Contains("disc 0 at (0, 5) m overlaps bed disc 0 by 1.758 of the smaller radius, beyond "
                      "guards.max_overlap = 1"));
  // Across the periodic seam: x = 399.5 m is 0.5 m from the bed disc at x = 0 (L = 400 m).
  CHECK_THAT(error_with(BedType::smooth, "399.5,5,10\n"), Contains("overlaps bed disc 0"));
  // Resting in the dip between two bed discs is below R_S + r but overlaps nothing: fine.
  const double dip = std::sqrt(16.6 * 16.6 - 6.6 * 6.6);
  CHECK(error_with(BedType::smooth, "6.6," + std::to_string(dip) + ",10\n").empty());
  // The guard's own limit decides: a slight overlap passes the default and fails a strict guard.
  CHECK(error_with(BedType::smooth, "0,16,10\n").empty());
  CHECK_THAT(error_with(BedType::smooth, "0,16,10\n", 0.05), Contains("overlaps bed disc 0 by 0.09091"));
  // The flat bed is the wall y = 0.
  CHECK_THAT(error_with(BedType::flat, "100,2,10\n", 0.5),
             Contains("disc 0 at y = 2 m overlaps the flat bed by 0.8 of its radius, beyond guards.max_overlap = 0.5"));
  CHECK(error_with(BedType::flat, "100,9,10\n", 0.5).empty());

  // Through the command line the start is refused with exit 2, never a run that trips a guard.
  const fs::path scene = scene_with_start(dir, "rough", "x,y\n100,-20\n");
  const auto r = chute::testing::shell(kBinary + " run " + scene.string() + " -q -o " + (dir / "out.h5").string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("below the bed's centre line"));
  CHECK(r.output.find("integration.dt") == std::string::npos);
}

TEST_CASE("start file: radii too small or too large for the chute are refused", "[start]") {
  // r >= 1e-9 L (rounding of positions near x = L, 32-bit cell columns); r <= L/4 (one image).
  const fs::path dir = fresh_dir("radius");
  const fs::path csv = dir / "discs.csv";
  const Scene s = file_scene(BedType::none, csv);  // L = 400 m
  write(csv, "x,y,radius\n100,50,1e-12\n");
  CHECK_THAT(start_error(s),
             Contains("disc 0 has radius = 1e-12 m; valid: 1e-9 L = 4e-07 m <= radius <= L/4 = 100 m (L = 400 m)"));
  write(csv, "x,y,radius\n100,500,101\n");
  CHECK_THAT(start_error(s), Contains("disc 0 has radius = 101 m; valid:"));
  write(csv, "x,y,radius\n100,50,0\n");
  CHECK_THAT(start_error(s), Contains("disc 0 has radius = 0 m"));
  write(csv, "x,y,radius\n100,50,5e-7\n300,500,100\n");
  CHECK(start_error(s).empty());
  // A mass that is zero to arithmetic (a subnormal one) is refused too: forces are divided by it.
  write(csv, "x,y,mass\n100,50,1e-320\n");
  CHECK_THAT(start_error(s), Contains("discs.csv:2: column mass = '1e-320' is too large or too small for a double"));
  write(csv, "x,y,radius,mass\n100,50,1e-6,1e-300\n");
  CHECK_THAT(start_error(s), Contains("disc 0 has the moment of inertia f m r^2 = 5e-313 kg m^2"));
}

TEST_CASE("start file: positions beyond 1e6 L are refused - the image counter must not overflow", "[start]") {
  const fs::path dir = fresh_dir("position");
  const fs::path csv = dir / "discs.csv";
  const Scene s = file_scene(BedType::none, csv);  // L = 400 m
  write(csv, "x,y\n100,50\n1e300,50\n");
  CHECK_THAT(start_error(s), Contains("disc 1 has x = 1e+300 m; valid: |x| <= 1e6 L = 4e+08 m (L = 400 m)"));
  write(csv, "x,y\n-4.1e8,50\n");
  CHECK_THAT(start_error(s), Contains("disc 0 has x = -4.1e+08 m"));
  write(csv, "x,y\n100,1e300\n");
  CHECK_THAT(start_error(s), Contains("disc 0 has y = 1e+300 m; valid: |y| <= 1e6 L = 4e+08 m"));
  // Within the bound the image counter holds the start's periodic images exactly.
  write(csv, "x,y\n100,50\n-200000100,50\n");
  const Discs d = initial_discs(s, build_chute(s));
  CHECK(d.image[1] == -500001);
  CHECK(d.x[1] + static_cast<double>(d.image[1]) * 400.0 == -200000100.0);

  // The tester's case: x = 1e300 ran to exit 0 with the counter at -2147483648. Now exit 2.
  const fs::path scene = scene_with_start(dir, "none", "x,y\n1e300,50\n");
  const auto r = chute::testing::shell(kBinary + " run " + scene.string() + " -q -o " + (dir / "out.h5").string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("disc 0 has x = 1e+300 m; valid: |x| <= 1e6 L"));
  CHECK_FALSE(fs::exists(dir / "out.h5"));
}

TEST_CASE("scene: integration.dt must be a normal number - and steps times dt a finite time", "[start]") {
  const std::string base = "chute:\n  angle_deg: 20\nbed:\n  type: smooth\nintegration:\n";
  auto error_of = [&](const std::string& integration) -> std::string {
    try {
      load_scene_text(base + integration, "scene.yaml");
    } catch (const SceneError& e) {
      return e.what();
    }
    return {};
  };
  // 4.9e-324 passed "dt > 0" and then made dt^2 zero: a run that computes nothing.
  CHECK(error_of("  dt: 4.9e-324\n  steps: 10\n") ==
        "scene.yaml:6: integration.dt = 4.9e-324: a subnormal number, too small to compute with (a nonzero "
        "number must be at least 2.2250738585072014e-308 in magnitude); valid: dt > 0 (s)");
  CHECK(error_of("  dt: 2.2250738585072014e-308\n  steps: 10\n").empty());
  // Every output carries step * dt as its time.
  CHECK_THAT(error_of("  dt: 1e300\n  steps: 9000000000000000000\n"),
             Contains("scene.yaml:7: integration.steps = 9000000000000000000: steps * dt = inf s is not a finite time"));
  CHECK_THAT(error_of("  dt: 1e-300\n  end_time: 1e300\n"), Contains("more than a run can count"));
  // Any other key takes the same rule.
  CHECK_THAT(error_of("  dt: 0.001\n  steps: 10\nparticles:\n  mass: 1e-310\n"),
             Contains("particles.mass = 1e-310: a subnormal number"));
}

TEST_CASE("scene: initial.first_row_height_R and chute.length_R have upper bounds", "[start]") {
  const std::string base = "chute:\n  angle_deg: 20\nbed:\n  type: smooth\nintegration:\n  dt: 0.001\n  steps: 10\n";
  auto error_of = [&](const std::string& extra) -> std::string {
    try {
      load_scene_text(base + extra, "scene.yaml");
    } catch (const SceneError& e) {
      return e.what();
    }
    return {};
  };
  CHECK_THAT(error_of("initial:\n  first_row_height_R: 1e300\n"),
             Contains("scene.yaml:9: initial.first_row_height_R = 1e300: out of range; valid: -1e+06 <= "
                      "first_row_height_R <= 1e+06 (units of R)"));
  CHECK(error_of("initial:\n  first_row_height_R: 1e6\n").empty());
  const std::string long_chute = "chute:\n  angle_deg: 20\n  length_R: 1e12\nbed:\n  type: smooth\nintegration:\n"
                                 "  dt: 0.001\n  steps: 10\n";
  try {
    load_scene_text(long_chute, "scene.yaml");
    FAIL("length_R = 1e12 loaded");
  } catch (const SceneError& e) {
    CHECK(e.key() == "chute.length_R");
    CHECK_THAT(e.what(), Contains("scene.yaml:3: chute.length_R = 1e12: out of range; valid: 4 <= length_R <= 1e+09"));
  }
}

TEST_CASE("scene: a NUL byte anywhere is refused with its line - the stored scene is never cut", "[start]") {
  using namespace std::string_literals;
  const std::string scene = "chute:\n  angle_deg: 20\nbed:\n  type: smooth  # the paper's \0 bed\n"
                            "integration:\n  dt: 0.001\n  steps: 10\n"s;
  try {
    load_scene_text(scene, "scene.yaml");
    FAIL("a scene with a NUL byte loaded");
  } catch (const SceneError& e) {
    CHECK(e.line() == 4);
    CHECK(std::string(e.what()) == "scene.yaml:4: a NUL byte (column 31); scene files are text and hold no NUL bytes");
  }
  const fs::path dir = fresh_dir("nul");
  const auto r = chute::testing::shell(kBinary + " check " + write(dir / "nul.yaml", scene).string());
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("nul.yaml:4: a NUL byte"));
}

TEST_CASE("messages: a long value is echoed cut at 80 characters with its length - numbers short", "[start]") {
  const std::string huge(900'000, '7');
  try {
    load_scene_text("chute:\n  angle_deg: 20x" + huge + "\nbed:\n  type: smooth\nintegration:\n  dt: 0.001\n"
                    "  steps: 10\n", "scene.yaml");
    FAIL("loaded");
  } catch (const SceneError& e) {
    const std::string message = e.what();
    CHECK(message.size() < 400);
    CHECK_THAT(message, Contains("chute.angle_deg = 20x" + std::string(77, '7') + "... (900003 characters): not a number"));
  }
  try {
    load_scene_text("chute:\n  angle_deg: 20\nbed:\n  type: smooth\nintegration:\n  dt: 0.001\n  steps: 10\n",
                    "scene.yaml", {"initial.kind=" + huge});
    FAIL("loaded");
  } catch (const SceneError& e) {
    CHECK(std::string(e.what()).size() < 600);
    CHECK_THAT(e.what(), Contains("... (900000 characters): not a valid choice"));
  }
  // A value cut inside a multi-byte character is cut before it: the message stays UTF-8.
  try {
    load_scene_text("chute:\n  angle_deg: " + std::string(79, 'a') + "\xc3\xa9\xc3\xa9\nbed:\n  type: smooth\n"
                    "integration:\n  dt: 0.001\n  steps: 10\n", "scene.yaml");
    FAIL("loaded");
  } catch (const SceneError& e) {
    CHECK_THAT(e.what(), Contains(std::string(79, 'a') + "\xc3\xa9... (81 characters)"));
  }
  // Numbers the user gave are printed with four digits, not with all 301 of 1e300.
  const auto r = chute::testing::shell(kBinary + " check " + CHUTE_SOURCE_DIR +
                                       "/configs/quick-smooth-20.yaml --set initial.spacing_R=1e300");
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("initial.spacing_R = 1e+300: wider than the chute (L = 25.08 R)"));
  CHECK(r.output.size() < 300);
  // And values in a start file: a 900 KB cell is cut too.
  const fs::path dir = fresh_dir("echo");
  const fs::path csv = write(dir / "discs.csv", "x,y\n100,z" + huge + "\n");
  const Scene s = file_scene(BedType::none, csv);
  CHECK_THAT(start_error(s), Contains("column y = 'z" + std::string(79, '7') + "... (900001 characters)' is not a number"));
}

TEST_CASE("start file: a UTF-8 byte order mark before the CSV header is accepted", "[start]") {
  const fs::path dir = fresh_dir("bom");
  const fs::path csv = write(dir / "discs.csv", "\xEF\xBB\xBFx,y,vx\n100,50,1.5\n");
  const Scene s = file_scene(BedType::none, csv);
  const DiscTable t = read_discs_csv(csv.string(), s);
  REQUIRE(t.x.size() == 1);
  CHECK(t.x[0] == 100);
  CHECK(t.vx[0] == 1.5);
  CHECK(start_error(s).empty());
}

TEST_CASE("files: a directory - a FIFO or a device is an I/O error (exit 4) - never a hang", "[start]") {
  const fs::path dir = fresh_dir("kinds");
  // The scene file itself.
  const fs::path fifo = dir / "scene.fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  CHECK_THROWS_AS(load_scene_file(fifo.string()), IoError);
  const std::string guarded = "timeout -s TERM 10 " + kBinary;
  for (const std::string& path : {fifo.string(), dir.string(), std::string("/dev/null")}) {
    for (const std::string& command : {" check " + path, " run " + path + " -o " + (dir / "out.h5").string()}) {
      const auto r = chute::testing::shell(guarded + command);
      INFO(command << path << ": " << r.output);
      CHECK(r.code == 4);  // timeout(1) would make it 124
      CHECK_THAT(r.output, Contains("not a regular file"));
    }
  }
  // initial.file: a directory (named like a CSV file, or not), a FIFO, a device.
  const fs::path csv_dir = dir / "start.csv";
  fs::create_directories(csv_dir);
  REQUIRE(::mkfifo((dir / "fifo.csv").c_str(), 0600) == 0);
  REQUIRE(::mkfifo((dir / "fifo.h5").c_str(), 0600) == 0);
  for (const std::string& start : {csv_dir.string(), dir.string(), (dir / "fifo.csv").string(),
                                   (dir / "fifo.h5").string(), std::string("/dev/zero")}) {
    const fs::path scene = write(dir / "scene.yaml", "chute:\n  angle_deg: 20\n  length_R: 40\nbed:\n  type: none\n"
                                                     "initial:\n  kind: file\n  file: " + start +
                                                     "\nintegration:\n  dt: 1e-4\n  steps: 20\n");
    const auto r = chute::testing::shell(guarded + " check " + scene.string());
    INFO(start << ": " << r.output);
    CHECK(r.code == 4);
    CHECK_THAT(r.output, Contains("I/O failure: cannot read initial.file '" + start + "': it is a"));
    CHECK(r.output.find("empty CSV file") == std::string::npos);
    Scene s = file_scene(BedType::none, start);
    CHECK_THROWS_AS(initial_discs(s, build_chute(s)), IoError);
  }
}

TEST_CASE("start file: an HDF5 start declaring more discs than memory holds is refused before it is read", "[start]") {
  if (!have_h5py()) {
    WARN("h5py missing: the declared-size case is not checked");
    return;
  }
  const fs::path dir = fresh_dir("declared");
  const fs::path h5 = dir / "huge.h5";
  // 10^12 rows declared, none written: a file of a few kilobytes.
  const auto made = chute::testing::shell(std::string(CHUTE_PYTHON) + " -c \"import h5py\n"
                                          "with h5py.File('" + h5.string() + "', 'w') as f:\n"
                                          "  f.create_dataset('position', (10**12, 2), chunks=(1024, 2), compression='gzip')\n"
                                          "  f.create_dataset('radius', (10**12,), chunks=(1024,), compression='gzip')\n"
                                          "  f.create_dataset('mass', (10**12,), chunks=(1024,), compression='gzip')\n\"");
  REQUIRE(made.code == 0);
  REQUIRE(fs::file_size(h5) < 100000);
  const fs::path scene = write(dir / "huge.yaml", "chute:\n  angle_deg: 20\n  length_R: 40\nbed:\n  type: none\n"
                                                  "initial:\n  kind: file\n  file: huge.h5\nintegration:\n"
                                                  "  dt: 1e-4\n  steps: 20\n");
  const auto r = chute::testing::shell("timeout -s KILL 60 " + kBinary + " check " + scene.string());
  INFO(r.output);
  CHECK(r.code == 4);
  CHECK_THAT(r.output, Contains("declares 1000000000000 discs"));
}
