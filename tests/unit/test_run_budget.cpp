// What a run costs, known before it starts: a scene whose bed or discs cannot fit in the
// machine's memory is refused at once saying how much it would need (never a bad_alloc after
// gigabytes), `check` counts the bed and the lattice without building them, and the output size
// it prints is an upper bound of the file the run writes.

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "core/errors.hpp"
#include "scene/scene_loader.hpp"
#include "setup/bed.hpp"
#include "setup/budget.hpp"
#include "setup/derived.hpp"
#include "setup/initial_state.hpp"
#include "support/shell_support.hpp"

using namespace chute;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) { return chute::testing::fresh_test_dir("budget", name); }

const std::string kBinary = CHUTE_BINARY;
const std::string kQuick = std::string(CHUTE_SOURCE_DIR) + "/configs/quick-smooth-20.yaml";

fs::path write(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The SceneError of `f`, or a default one with an empty key when it does not throw.
template <class F>
SceneError error_of(F&& f) {
  try {
    f();
  } catch (const SceneError& e) {
    return e;
  }
  return SceneError("", 0, "");
}

}  // namespace

TEST_CASE("budget: a bed too large for memory is refused at once saying what it needs", "[budget]") {
  // 1e12 R is beyond the cell list's 32-bit columns: the loader's range says so.
  auto t0 = std::chrono::steady_clock::now();
  auto r = chute::testing::shell(kBinary + " check " + kQuick + " --set chute.length_R=1e12");
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("chute.length_R=1e12: out of range; valid: 4 <= length_R <= 1e+09 (units of R)"));
  // Within the range, a bed of tiny discs needs 5e14 of them: more than any machine has memory
  // for. `check` and `run` say so in milliseconds (the old build_chute ended in bad_alloc).
  const std::string tiny_bed = " --set chute.length_R=1e9 --set bed.radius_ratio=1e-6";
  r = chute::testing::shell(kBinary + " check " + kQuick + tiny_bed);
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("chute.length_R = 1e+09: the smooth bed needs up to 5e+14 discs of R_S = 1e-05 m, "
                                "64 PB at the run's peak (128 B per bed disc); this machine has "));
  CHECK_THAT(r.output, Contains(" of physical memory, enough for at most "));
  const fs::path dir = fresh_dir("bed");
  r = chute::testing::shell(kBinary + " run " + kQuick + tiny_bed + " -q -o " + (dir / "x.h5").string());
  CHECK(r.code == 2);
  CHECK_FALSE(fs::exists(dir / "x.h5"));
  CHECK(seconds_since(t0) < 5);
}

TEST_CASE("budget: the bed and the discs are held against the budget with the count that fits", "[budget]") {
  Scene s;  // smooth bed, R_S = 6.6 m, Gear with rotation
  s.chute.length_R = 1e6;
  s.integration.steps = 10;
  const double budget = 100e6;
  SceneError e = error_of([&] { check_bed_fits(s, budget); });
  CHECK(e.key() == "chute.length_R");
  CHECK_THAT(e.what(), Contains("chute.length_R = 1e+06: the smooth bed needs up to 757577 discs of R_S = 6.6 m, "
                                "161 MB at the run's peak (128 B per bed disc); this machine has 100 MB of physical "
                                "memory, enough for at most 281250 bed discs: chute.length_R <= 3.712e+05"));
  s.chute.length_R = 3.7e5;
  CHECK_NOTHROW(check_bed_fits(s, budget));
  s.chute.length_R = 3.75e5;
  CHECK_THROWS_AS(check_bed_fits(s, budget), SceneError);

  // Flowing discs: 384 B each with Gear, 256 B with the Verlet methods, in a free box.
  s.bed.type = BedType::none;
  s.chute.length_R = 1e4;
  const double gear_fit = std::floor((1e9 - memory_need(s, 0, 0).fixed) / 384);
  CHECK(memory_need(s, 1, 0).per_flow_disc == 384);
  CHECK_NOTHROW(check_discs_fit(s, gear_fit, "particles.count", "particles.count = n", 1e9));
  e = error_of([&] { check_discs_fit(s, gear_fit + 1, "particles.count", "particles.count = n", 1e9); });
  CHECK(e.key() == "particles.count");
  CHECK_THAT(e.what(), Contains("particles.count = n: 2437501 discs need 1 GB at the run's peak (384 B per disc with "
                                "gear-3/16); this machine has 1 GB of physical memory, enough for at most 2437500 "
                                "discs here"));
  s.integration.integrator = IntegratorKind::velocity_verlet;
  CHECK_NOTHROW(check_discs_fit(s, gear_fit + 1, "particles.count", "particles.count = n", 1e9));
  // Cluster tracking keeps the pairs within lambda R: more of them for a longer reach.
  s.clusters.interval = 100;
  const double near = memory_need(s, 1e6, 0).per_flow_disc;
  s.clusters.lambda = 6;
  CHECK(memory_need(s, 1e6, 0).per_flow_disc > 3 * (near - 256));
  // A kink detector keeps every energy sample: 10^12 of them cannot be kept.
  s.regime.detect_kink = true;
  s.output.energy_interval = 1;
  s.integration.steps = 1'000'000'000'000;
  e = error_of([&] { check_bed_fits(s, 25e9); });
  CHECK(e.key() == "output.energy_interval");
  CHECK_THAT(e.what(), Contains("regime.detect_kink keeps every energy sample in memory, and 1e+12 samples"));
  // Profile bins: the writer fills 1024 records of each bin series at a time.
  s.regime.detect_kink = false;
  s.profiles.interval = 10;
  s.profiles.bin_width_R = 0.0008;  // 100000 bins: 835 MB
  e = error_of([&] { check_bed_fits(s, 500e6); });
  CHECK(e.key() == "profiles.bin_width_R");
  CHECK_THAT(e.what(), Contains("100000 bins need 835 MB"));
}

TEST_CASE("budget: check counts a lattice of 10^7 discs without allocating them", "[budget]") {
  // Under a 600 MB address-space limit: the old check built the lattice (about 1 GB here) and
  // died of bad_alloc (exit 70); counting costs nothing per disc.
  const std::string scene = kQuick + " --set particles.count=10000000 --set bed.type=none --set effects.gravity=false";
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = chute::testing::shell("ulimit -v 600000; " + kBinary + " check " + scene);
  INFO(r.output);
  const Scene s = load_scene_file(kQuick, {"particles.count=10000000", "bed.type=none", "effects.gravity=false"}).scene;
  if (memory_need(s, 1e7, 0).total() > physical_memory_bytes()) {  // the run would not fit: refused, at once
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Contains("physical memory"));
  } else {
    CHECK(r.code == 0);
    CHECK_THAT(r.output, Contains("flow discs                 10000000 (R = 10 m, M = 1 kg)"));
  }
  CHECK(seconds_since(t0) < 3);
  // 10^8 discs: refused or counted, in no time either way.
  const auto big = chute::testing::shell("ulimit -v 600000; " + kBinary + " check " + kQuick +
                                         " --set particles.count=100000000 --set bed.type=none "
                                         "--set effects.gravity=false");
  INFO(big.output);
  CHECK((big.code == 0 || (big.code == 2 && big.output.find("physical memory") != std::string::npos)));
  CHECK(seconds_since(t0) < 5);
}

TEST_CASE("budget: check's bed count and length are the built bed's, for every bed and seed", "[budget]") {
  for (const BedType type : {BedType::smooth, BedType::rough, BedType::flat, BedType::none})
    for (const double length_R : {4.0, 25.0, 50.0, 123.4, 2000.0})
      for (std::uint64_t seed = 1; seed <= 20; ++seed) {
        Scene s;
        s.bed.type = type;
        s.chute.length_R = length_R;
        s.seed = seed;
        const Chute chute = build_chute(s);
        const BedSize size = measure_bed(s);
        INFO(to_string(type) << " length_R " << length_R << " seed " << seed);
        CHECK(size.discs == static_cast<long>(chute.bed.size()));
        CHECK(size.length == chute.length);  // bit for bit: the same walk
        CHECK(static_cast<double>(size.discs) <= bed_disc_bound(s));
      }
}

TEST_CASE("budget: the printed output bound holds the file at 400 - 4000 and 40000 discs", "[budget]") {
  const fs::path dir = fresh_dir("output");
  struct Case {
    const char* what;
    long discs;
    double length_R;
    std::string extra;
  };
  const std::string gear = "  integrator: gear-3/16\n", verlet = "  integrator: velocity-verlet\n";
  const std::string observers = "profiles:\n  interval: 20\n  bin_width_R: 0.5\nclusters:\n  interval: 20\n"
                                "  min_steps: 10\nregime:\n  detect_kink: true\n";
  const Case cases[] = {
      {"400 discs, Gear", 400, 40, gear},
      {"4000 discs, Gear, profiles and clusters", 4000, 400, gear + observers},
      {"4000 discs, velocity Verlet", 4000, 400, verlet},
      {"40000 discs, Gear", 40000, 1000, gear},
  };
  for (const Case& c : cases) {
    const bool with_observers = c.extra.find("profiles") != std::string::npos;
    const std::string integration = with_observers ? c.extra.substr(0, c.extra.find("profiles")) : c.extra;
    const std::string rest = with_observers ? c.extra.substr(c.extra.find("profiles")) : "";
    const fs::path scene = write(dir / "scene.yaml",
                                 "chute:\n  angle_deg: 20\n  length_R: " + std::to_string(c.length_R) +
                                     "\nbed:\n  type: smooth\nparticles:\n  count: " + std::to_string(c.discs) +
                                     "\neffects:\n  normal_damping: true\n  friction: haff_werner\n  gravity: true\n"
                                     "integration:\n" + integration + "  dt: 5e-5\n  steps: 200\noutput:\n"
                                     "  energy_interval: 10\n  trajectory_interval: 10\n  flush_interval: 50\n" + rest);
    const double bound = derive_quantities(load_scene_file(scene.string()).scene).output_bytes;
    const fs::path out = dir / "run.h5";
    const auto r = chute::testing::shell(kBinary + " run " + scene.string() + " -q --overwrite -o " + out.string());
    INFO(c.what << ": " << r.output);
    REQUIRE(r.code == 0);
    const auto size = static_cast<double>(fs::file_size(out));
    INFO("file " << size << " B, bound " << bound << " B");
    CHECK(size <= bound);
    // The line check prints is that bound.
    char expected[64];
    std::snprintf(expected, sizeof expected, "output size (upper bound)  %.3g MB", bound / 1e6);
    CHECK_THAT(chute::testing::shell(kBinary + " check " + scene.string()).output, Contains(expected));
  }

  // Data deflate cannot shrink (random positions, velocities and spins, every frame written):
  // the bound stays within 3 times the file, so it is worth reading.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::string csv = "x,y,vx,vy,omega\n";
  const int columns = 200;
  for (int i = 0; i < 40000; ++i) {
    char row[160];
    std::snprintf(row, sizeof row, "%.17g,%.17g,%.17g,%.17g,%.17g\n", (i % columns + 0.5) * 25.0 + 2 * u(rng),
                  (i / columns + 0.5) * 25.0 + 2 * u(rng), 3 * u(rng), 3 * u(rng), u(rng));
    csv += row;
  }
  write(dir / "random.csv", csv);
  const fs::path scene = write(dir / "random.yaml",
                               "chute:\n  angle_deg: 0\n  length_R: 500\nbed:\n  type: none\ninitial:\n  kind: file\n"
                               "  file: random.csv\nintegration:\n  integrator: velocity-verlet\n  dt: 1e-3\n  steps: 10\n"
                               "output:\n  energy_interval: 1\n  trajectory_interval: 1\n");
  const double bound = derive_quantities(load_scene_file(scene.string()).scene).output_bytes;
  const fs::path out = dir / "random.h5";
  const auto r = chute::testing::shell(kBinary + " run " + scene.string() + " -q -o " + out.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto size = static_cast<double>(fs::file_size(out));
  INFO("file " << size << " B, bound " << bound << " B");
  CHECK(size <= bound);
  CHECK(bound <= 3 * size);
}

TEST_CASE("budget: the output bound counts the contacts and the coarse-grained fields a run writes", "[budget]") {
  const fs::path dir = fresh_dir("observer-groups");
  const std::string base = "chute:\n  angle_deg: 20\n  length_R: 12\nbed:\n  type: smooth\nparticles:\n  count: 30\n"
                           "effects:\n  normal_damping: true\n  friction: haff_werner\n  gravity: true\n"
                           "integration:\n  integrator: gear-3/16\n  dt: 5e-5\n  steps: 40000\n";
  const std::string contacts = "contacts:\n  interval: 20\n";
  const std::string coarse_grain = "coarse_grain:\n  interval: 20\n  average: 10\n  steady_tolerance: 0.05\n";
  auto bound_of = [&](const std::string& extra) {
    return derive_quantities(load_scene_file(write(dir / "scene.yaml", base + extra).string()).scene).output_bytes;
  };
  const double plain = bound_of("");
  const fs::path out = dir / "run.h5";
  const auto r = chute::testing::shell(kBinary + " run " + write(dir / "run.yaml", base + contacts + coarse_grain).string() +
                                       " -q -o " + out.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  // The rows the run wrote: contacts per frame, records and bins of the fields (h5py).
  const auto rows = chute::testing::shell(std::string(CHUTE_PYTHON) + " -c \"import h5py, sys; f = h5py.File(sys.argv[1]); "
                                          "print(f['observables/contacts/i'].shape[0], f['observables/contacts/step'].shape[0], "
                                          "*f['observables/coarse_grain/velocity'].shape[:2])\" " + out.string());
  INFO(rows.output);
  REQUIRE(rows.code == 0);
  double contact_rows = 0, frames = 0, records = 0, bins = 0;
  REQUIRE(std::sscanf(rows.output.c_str(), "%lf %lf %lf %lf", &contact_rows, &frames, &records, &bins) == 4);
  REQUIRE(contact_rows > frames);  // the discs touched: the group holds contacts, not only frames
  REQUIRE(records == 200);
  // A frame's step, time, count and offset; a contact's three int32 and seven doubles.
  const double contact_bytes = frames * 4 * 8 + contact_rows * (3 * 4 + 7 * 8);
  // The window's five cells; 30 doubles per bin over the 16 fields; two int32 flags per bin.
  const double field_bytes = records * (5 * 8 + bins * (30 * 8 + 2 * 4));
  INFO("bound " << plain << " B without the groups; contacts " << contact_bytes << " B, fields " << field_bytes << " B");
  CHECK(bound_of(contacts) >= plain + contact_bytes);
  CHECK(bound_of(coarse_grain) >= plain + field_bytes);
  CHECK(bound_of(contacts + coarse_grain) >= plain + contact_bytes + field_bytes);
}

TEST_CASE("budget: check prints the memory estimate a run is refused by", "[budget]") {
  const fs::path dir = fresh_dir("memory");
  const std::string plain = "chute:\n  angle_deg: 20\n  length_R: 400\nbed:\n  type: smooth\nparticles:\n  count: 4000\n"
                            "integration:\n  integrator: gear-3/16\n  dt: 5e-5\n  steps: 200\n";
  const std::string observed = plain + "contacts:\n  interval: 20\ncoarse_grain:\n  interval: 20\n";
  for (const std::string& text : {plain, observed}) {
    const fs::path scene = write(dir / "scene.yaml", text);
    const Scene s = load_scene_file(scene.string()).scene;
    const DerivedQuantities q = derive_quantities(s);
    const double refused_by = memory_need(s, static_cast<double>(q.flow_discs), static_cast<double>(q.bed_discs)).total();
    CHECK(q.memory_bytes == refused_by);
    char expected[64];
    std::snprintf(expected, sizeof expected, "memory (estimate)          %.3g MB", refused_by / 1e6);
    CHECK_THAT(chute::testing::shell(kBinary + " check " + scene.string()).output, Contains(expected));
  }
  // The contact list counts per disc, the fields' sums per bin.
  const Scene without = load_scene_file(write(dir / "plain.yaml", plain).string()).scene;
  const Scene with = load_scene_file(write(dir / "observed.yaml", observed).string()).scene;
  CHECK(memory_need(with, 4000, 0).per_flow_disc > memory_need(without, 4000, 0).per_flow_disc);
  CHECK(memory_need(with, 4000, 0).fixed > memory_need(without, 4000, 0).fixed);
}
