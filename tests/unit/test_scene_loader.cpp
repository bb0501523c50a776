// Tests for scene_loader: every error names source, line, key, value and the valid range.

#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "core/scene.hpp"
#include "scene/scene_loader.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using chute::SceneError;

namespace {

// The smallest valid scene: the three required keys plus a step count.
const std::string kMinimal =
    "chute:\n"
    "  angle_deg: 20\n"
    "bed:\n"
    "  type: smooth\n"
    "integration:\n"
    "  dt: 0.001\n"
    "  steps: 1000\n";

// Every key, none at its default.
const std::string kFull =
    "chute:\n"
    "  angle_deg: -12.5\n"
    "  length_R: 80\n"
    "  gravity: 3.5\n"
    "bed:\n"
    "  type: rough\n"
    "  radius_ratio: 0.5\n"
    "  effective_mass: infinite_mass\n"
    "particles:\n"
    "  count: 250\n"
    "  radius: 12.5\n"
    "  mass: 2\n"
    "  inertia_factor: 0.4\n"
    "contact:\n"
    "  k_N: 150\n"
    "  gamma_N: 0\n"
    "  gamma_S: 20\n"
    "  mu: 0.25\n"
    "effects:\n"
    "  normal_damping: true\n"
    "  clamp_normal_force: true\n"
    "  normal_damping_while: closing\n"
    "  friction: none\n"
    "  rotation: false\n"
    "  gravity: true\n"
    "initial:\n"
    "  kind: lattice\n"
    "  spacing_R: 2.5\n"
    "  disturbance_R: 0.1\n"
    "  first_row_height_R: 3\n"
    "integration:\n"
    "  integrator: velocity-verlet\n"
    "  dt: 0.0005\n"
    "  steps: 123456\n"
    "output:\n"
    "  energy_interval: 0\n"
    "  trajectory_interval: 50\n"
    "  flush_interval: 7\n"
    "profiles:\n"
    "  interval: 20\n"
    "  average: 3\n"
    "  bin_width_R: 0.5\n"
    "  height_R: 40\n"
    "clusters:\n"
    "  interval: 100\n"
    "  lambda: 2.5\n"
    "  min_steps: 300\n"
    "  check_interval: 5\n"
    "regime:\n"
    "  kink_after_time: 5\n"
    "  kink_min_slope_ratio: 4\n"
    "  kink_min_sharpness: 3\n"
    "  steady_window: 7\n"
    "guards:\n"
    "  max_overlap: 0.75\n"
    "  max_step_fraction: 0.25\n"
    "  on_trip: warn\n"
    "seed: 18446744073709551615\n";

chute::LoadedScene load(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  return chute::load_scene_text(yaml, "scene.yaml", overrides);
}

SceneError error_of(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  try {
    load(yaml, overrides);
  } catch (const SceneError& error) {
    return error;
  }
  throw std::runtime_error("expected a SceneError, the scene loaded");
}

SceneError file_error_of(const std::string& path) {
  try {
    chute::load_scene_file(path);
  } catch (const SceneError& error) {
    return error;
  }
  throw std::runtime_error("expected a SceneError, the scene loaded");
}

// kMinimal with one line replaced (the first occurrence of `from`).
std::string minimal_with(const std::string& from, const std::string& to) {
  std::string text = kMinimal;
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("minimal scene has no " + from);
  return text.replace(at, from.size(), to);
}

void check_same_scene(const chute::Scene& a, const chute::Scene& b) {
  CHECK(a.chute.angle_deg == b.chute.angle_deg);
  CHECK(a.chute.length_R == b.chute.length_R);
  CHECK(a.chute.gravity == b.chute.gravity);
  CHECK(a.bed.type == b.bed.type);
  CHECK(a.bed.radius_ratio == b.bed.radius_ratio);
  CHECK(a.bed.effective_mass == b.bed.effective_mass);
  CHECK(a.particles.count == b.particles.count);
  CHECK(a.particles.radius == b.particles.radius);
  CHECK(a.particles.mass == b.particles.mass);
  CHECK(a.particles.inertia_factor == b.particles.inertia_factor);
  CHECK(a.contact.k_N == b.contact.k_N);
  CHECK(a.contact.gamma_N == b.contact.gamma_N);
  CHECK(a.contact.gamma_S == b.contact.gamma_S);
  CHECK(a.contact.mu == b.contact.mu);
  CHECK(a.effects.clamp_normal_force == b.effects.clamp_normal_force);
  CHECK(a.effects.damping_phase == b.effects.damping_phase);
  CHECK(a.effects.slip == b.effects.slip);
  CHECK(a.effects.coulomb_cap == b.effects.coulomb_cap);
  CHECK(a.effects.lever_arm == b.effects.lever_arm);
  CHECK(a.bed.friction == b.bed.friction);
  CHECK(a.effects.friction == b.effects.friction);
  CHECK(a.initial.kind == b.initial.kind);
  CHECK(a.initial.spacing_R == b.initial.spacing_R);
  CHECK(a.initial.disturbance_R == b.initial.disturbance_R);
  CHECK(a.initial.first_row_height_R == b.initial.first_row_height_R);
  CHECK(a.initial.file == b.initial.file);
  CHECK(a.integration.integrator == b.integration.integrator);
  CHECK(a.integration.dt == b.integration.dt);
  CHECK(a.integration.steps == b.integration.steps);
  CHECK(a.output.energy_interval == b.output.energy_interval);
  CHECK(a.output.trajectory_interval == b.output.trajectory_interval);
  CHECK(a.output.flush_interval == b.output.flush_interval);
  CHECK(a.guards.max_overlap == b.guards.max_overlap);
  CHECK(a.guards.max_step_fraction == b.guards.max_step_fraction);
  CHECK(a.guards.on_trip == b.guards.on_trip);
  CHECK(a.guards.max_energy_residual == b.guards.max_energy_residual);
  CHECK(a.seed == b.seed);
}

// A fresh directory, removed again at the end of the test.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("chute_scene_loader_" + std::to_string(::getpid()) + "_" + name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string write(const std::string& name, const std::string& bytes) const {
    const fs::path file = path / name;
    fs::create_directories(file.parent_path());
    std::ofstream out(file, std::ios::binary);
    out << bytes;
    return file.string();
  }
};

}  // namespace

TEST_CASE("a full scene loads every value as written", "[scene_loader]") {
  const chute::LoadedScene loaded = load(kFull);
  const chute::Scene& s = loaded.scene;
  CHECK(s.chute.angle_deg == -12.5);
  CHECK(s.chute.length_R == 80.0);
  CHECK(s.chute.gravity == 3.5);
  CHECK(s.bed.type == chute::BedType::rough);
  CHECK(s.bed.radius_ratio == 0.5);
  CHECK(s.bed.effective_mass == chute::BedEffectiveMass::infinite_mass);
  CHECK(s.particles.count == 250);
  CHECK(s.particles.radius == 12.5);
  CHECK(s.particles.mass == 2.0);
  CHECK(s.particles.inertia_factor == 0.4);
  CHECK(s.contact.k_N == 150.0);
  CHECK(s.contact.gamma_N == 0.0);
  CHECK(s.contact.gamma_S == 20.0);
  CHECK(s.contact.mu == 0.25);
  CHECK(s.effects.clamp_normal_force);
  CHECK(s.effects.friction == chute::FrictionLaw::none);
  CHECK(s.initial.kind == chute::InitialKind::lattice);
  CHECK(s.initial.spacing_R == 2.5);
  CHECK(s.initial.disturbance_R == 0.1);
  CHECK(s.initial.first_row_height_R == 3.0);
  CHECK(s.initial.file.empty());
  CHECK(s.integration.integrator == chute::IntegratorKind::velocity_verlet);
  CHECK(s.integration.dt == 0.0005);
  CHECK(s.integration.steps == 123456);
  CHECK(s.output.energy_interval == 0);
  CHECK(s.output.trajectory_interval == 50);
  CHECK(s.output.flush_interval == 7);
  CHECK(s.guards.max_overlap == 0.75);
  CHECK(s.guards.max_step_fraction == 0.25);
  CHECK(s.guards.on_trip == chute::GuardAction::warn);
  CHECK(s.seed == 18446744073709551615ull);

  CHECK(loaded.verbatim_yaml == kFull);
  CHECK(loaded.source_path == "scene.yaml");
  CHECK(loaded.overrides.empty());
}

TEST_CASE("omitted keys get their documented defaults", "[scene_loader]") {
  const chute::Scene s = load(kMinimal).scene;
  CHECK(s.chute.angle_deg == 20.0);
  CHECK(s.chute.length_R == 50.0);
  CHECK(s.chute.gravity == 9.81);
  CHECK(s.bed.type == chute::BedType::smooth);
  CHECK(s.bed.radius_ratio == 0.66);
  CHECK(s.bed.effective_mass == chute::BedEffectiveMass::same_as_flow);
  CHECK(s.particles.count == 400);
  CHECK(s.particles.radius == 10.0);
  CHECK(s.particles.mass == 1.0);
  CHECK(s.particles.inertia_factor == 0.5);
  CHECK(s.contact.k_N == 100.0);
  CHECK(s.contact.gamma_N == 1000.0);
  CHECK(s.contact.gamma_S == 300.0);
  CHECK(s.contact.mu == 0.5);
  CHECK_FALSE(s.effects.normal_damping);  // effects are off unless asked
  CHECK_FALSE(s.effects.clamp_normal_force);
  CHECK(s.effects.friction == chute::FrictionLaw::none);
  CHECK_FALSE(s.effects.rotation);
  CHECK_FALSE(s.effects.gravity);
  CHECK(s.initial.kind == chute::InitialKind::lattice);
  CHECK(s.initial.spacing_R == 2.2);
  CHECK(s.initial.disturbance_R == 0.05);
  CHECK(s.initial.first_row_height_R == 2.5);
  CHECK(s.integration.integrator == chute::IntegratorKind::gear_3_16);
  CHECK(s.integration.dt == 0.001);
  CHECK(s.integration.steps == 1000);
  CHECK(s.output.energy_interval == 0);  // observables are off unless asked
  CHECK(s.output.trajectory_interval == 0);
  CHECK(s.output.flush_interval == 10000);
  CHECK(s.guards.max_overlap == 1.0);
  CHECK(s.guards.on_trip == chute::GuardAction::stop);
  CHECK(s.seed == 1u);
}

TEST_CASE("a missing required key is named", "[scene_loader]") {
  SECTION("integration.dt") {
    const SceneError e = error_of(minimal_with("  dt: 0.001\n", ""));
    CHECK(e.key() == "integration.dt");
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("scene.yaml: missing required key 'integration.dt'; valid: dt > 0 (s)"));
  }
  SECTION("chute.angle_deg (whole section missing)") {
    const SceneError e = error_of(minimal_with("chute:\n  angle_deg: 20\n", ""));
    CHECK(e.key() == "chute.angle_deg");
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("missing required key 'chute.angle_deg'"));
    CHECK_THAT(e.what(), Contains("-90 < angle_deg < 90 (degrees)"));
  }
  SECTION("bed.type lists the choices") {
    const SceneError e = error_of(minimal_with("bed:\n  type: smooth\n", ""));
    CHECK(e.key() == "bed.type");
    CHECK_THAT(e.what(), Contains("one of smooth, rough, flat, none"));
  }
}

TEST_CASE("values of the wrong type are rejected", "[scene_loader]") {
  SECTION("a word where a number is expected") {
    const SceneError e = error_of(minimal_with("angle_deg: 20", "angle_deg: twenty"));
    CHECK(e.key() == "chute.angle_deg");
    CHECK(e.line() == 2);
    CHECK_THAT(
        e.what(),
        Contains(
            "scene.yaml:2: chute.angle_deg = twenty: not a number; valid: -90 < angle_deg < 90 (degrees)"));
  }
  SECTION("a quoted number is a string") {
    const SceneError e = error_of(minimal_with("angle_deg: 20", "angle_deg: \"20\""));
    CHECK(e.key() == "chute.angle_deg");
    CHECK(e.line() == 2);
    CHECK_THAT(e.what(), Contains("chute.angle_deg = \"20\": expected a number, got a quoted string"));
  }
  SECTION("a float where an integer is expected") {
    const SceneError e = error_of(minimal_with("steps: 1000", "steps: 3.5"));
    CHECK(e.key() == "integration.steps");
    CHECK(e.line() == 7);
    CHECK_THAT(
        e.what(),
        Contains("scene.yaml:7: integration.steps = 3.5: not an integer; valid: integer steps >= 0 (steps)"));
  }
  SECTION("exponent notation is not an integer") {
    const SceneError e = error_of(minimal_with("steps: 1000", "steps: 1e3"));
    CHECK(e.key() == "integration.steps");
    CHECK_THAT(e.what(), Contains("integration.steps = 1e3: not an integer"));
  }
  SECTION("a mapping where a scalar is expected") {
    const SceneError e = error_of(minimal_with("dt: 0.001", "dt: {value: 0.001}"));
    CHECK(e.key() == "integration.dt");
    CHECK(e.line() == 6);
    CHECK_THAT(
        e.what(),
        Contains("integration.dt = {value: 0.001}: expected a number, got a mapping; valid: dt > 0 (s)"));
  }
  SECTION("a key without a value") {
    const SceneError e = error_of(minimal_with("dt: 0.001", "dt:"));
    CHECK(e.key() == "integration.dt");
    CHECK(e.line() == 6);
    CHECK_THAT(e.what(), Contains("integration.dt = (no value): expected a number, got no value"));
  }
  SECTION("yes is not a boolean") {
    const SceneError e = error_of(kMinimal + "effects:\n  clamp_normal_force: yes\n");
    CHECK(e.key() == "effects.clamp_normal_force");
    CHECK(e.line() == 9);
    CHECK_THAT(
        e.what(),
        Contains("scene.yaml:9: effects.clamp_normal_force = yes: not a boolean; valid: true or false"));
  }
  SECTION("an unknown choice lists the valid ones") {
    const SceneError e = error_of(minimal_with("type: smooth", "type: bumpy"));
    CHECK(e.key() == "bed.type");
    CHECK(e.line() == 4);
    CHECK_THAT(
        e.what(),
        Contains(
            "scene.yaml:4: bed.type = bumpy: not a valid choice; valid: one of smooth, rough, flat, none"));
  }
  SECTION("a section that is not a mapping") {
    const SceneError e = error_of(kMinimal + "output: 5\n");
    CHECK(e.key() == "output");
    CHECK(e.line() == 8);
    CHECK_THAT(e.what(), Contains("scene.yaml:8: output = 5: a section must be a mapping of keys "
                                  "(energy_interval, trajectory_interval, energy_every, trajectory_every, flush_interval)"));
  }
  SECTION("a top level that is not a mapping") {
    const SceneError e = error_of("- chute\n- bed\n");
    CHECK(e.key().empty());
    CHECK(e.line() == 1);
    CHECK_THAT(e.what(), Contains("scene.yaml:1: the top level must be a mapping of sections"));
  }
}

TEST_CASE("values out of range are rejected with the valid range", "[scene_loader]") {
  SECTION("angle 95") {
    const SceneError e = error_of(minimal_with("angle_deg: 20", "angle_deg: 95"));
    CHECK(e.key() == "chute.angle_deg");
    CHECK(e.line() == 2);
    CHECK(std::string(e.what()) ==
          "scene.yaml:2: chute.angle_deg = 95: out of range; valid: -90 < angle_deg < 90 (degrees)");
  }
  SECTION("dt 0") {
    const SceneError e = error_of(minimal_with("dt: 0.001", "dt: 0"));
    CHECK(e.key() == "integration.dt");
    CHECK(e.line() == 6);
    CHECK(std::string(e.what()) == "scene.yaml:6: integration.dt = 0: out of range; valid: dt > 0 (s)");
  }
  SECTION("dt -1") {
    const SceneError e = error_of(minimal_with("dt: 0.001", "dt: -1"));
    CHECK(e.key() == "integration.dt");
    CHECK(e.line() == 6);
    CHECK_THAT(e.what(), Contains("integration.dt = -1: out of range; valid: dt > 0 (s)"));
  }
  SECTION("dt .inf is not finite") {
    const SceneError e = error_of(minimal_with("dt: 0.001", "dt: .inf"));
    CHECK(e.key() == "integration.dt");
    CHECK(e.line() == 6);
    CHECK_THAT(e.what(), Contains("integration.dt = .inf: not a finite number; valid: dt > 0 (s)"));
  }
  SECTION("first_row_height_R .nan is not finite") {
    const SceneError e = error_of(kMinimal + "initial:\n  first_row_height_R: .nan\n");
    CHECK(e.key() == "initial.first_row_height_R");
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(), Contains("initial.first_row_height_R = .nan: not a finite number"));
  }
  SECTION("count 0") {
    const SceneError e = error_of(kMinimal + "particles:\n  count: 0\n");
    CHECK(e.key() == "particles.count");
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(), Contains("scene.yaml:9: particles.count = 0: out of range; valid: integer 1 <= "
                                  "count <= 100000000 (discs)"));
  }
  SECTION("negative seed") {
    const SceneError e = error_of(kMinimal + "seed: -1\n");
    CHECK(e.key() == "seed");
    CHECK(e.line() == 8);
    CHECK_THAT(e.what(),
               Contains("seed = -1: out of range; valid: integer 0 <= seed <= 18446744073709551615"));
  }
  SECTION("seed above 2^64 - 1") {
    const SceneError e = error_of(kMinimal + "seed: 18446744073709551616\n");
    CHECK(e.key() == "seed");
    CHECK_THAT(e.what(), Contains("out of range"));
  }
  SECTION("flush_interval 0") {
    const SceneError e = error_of(kMinimal + "output:\n  flush_interval: 0\n");
    CHECK(e.key() == "output.flush_interval");
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(), Contains("valid: integer flush_interval >= 1 (steps)"));
  }
}

TEST_CASE("unknown keys are rejected with the nearest valid key", "[scene_loader]") {
  SECTION("misspelt key") {
    const SceneError e = error_of(minimal_with("angle_deg: 20", "angel_deg: 20"));
    CHECK(e.key() == "chute.angel_deg");
    CHECK(e.line() == 2);
    CHECK(std::string(e.what()) ==
          "scene.yaml:2: unknown key 'chute.angel_deg'; did you mean 'chute.angle_deg'?");
  }
  SECTION("unknown section") {
    const SceneError e = error_of(minimal_with("chute:", "chutes:"));
    CHECK(e.key() == "chutes");
    CHECK(e.line() == 1);
    CHECK_THAT(e.what(), Contains("scene.yaml:1: unknown key 'chutes'; did you mean 'chute'?"));
  }
  SECTION("key in the wrong section") {
    const SceneError e = error_of(kMinimal + "output:\n  mu: 0.3\n");
    CHECK(e.key() == "output.mu");
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(), Contains("unknown key 'output.mu'; did you mean 'contact.mu'?"));
  }
  SECTION("nothing close: the valid keys of the section are listed") {
    const SceneError e = error_of(kMinimal + "output:\n  zzzzzz: 1\n");
    CHECK(e.key() == "output.zzzzzz");
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(),
               Contains("valid keys in output: energy_interval, trajectory_interval, energy_every, trajectory_every, "
                                  "flush_interval"));
  }
}

TEST_CASE("malformed YAML reports the parser's line", "[scene_loader]") {
  SECTION("a value continued on a deeper-indented line") {
    const SceneError e = error_of(minimal_with("  type: smooth\n", "  type: smooth\n    extra: 1\n"));
    CHECK(e.key().empty());
    CHECK(e.line() == 5);
    CHECK_THAT(e.what(), Contains("scene.yaml:5: malformed YAML: illegal map value"));
  }
  SECTION("an unclosed flow sequence is reported where the input ends") {
    const SceneError e = error_of("chute:\n  angle_deg: 20\nbed: [smooth,\n  type: rough\n");
    CHECK(e.key().empty());
    CHECK(e.line() == 5);
    CHECK_THAT(e.what(), Contains("scene.yaml:5: malformed YAML: end of sequence flow not found"));
  }
}

TEST_CASE("empty scenes and multiple documents are rejected", "[scene_loader]") {
  SECTION("empty text") {
    const SceneError e = error_of("");
    CHECK(e.key().empty());
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("scene.yaml: the scene is empty"));
  }
  SECTION("only a comment") {
    const SceneError e = error_of("# nothing here\n");
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("the scene is empty"));
  }
  SECTION("two documents") {
    const SceneError e = error_of(kMinimal + "---\nseed: 3\n");
    CHECK(e.key().empty());
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(), Contains("scene.yaml:9: a second YAML document"));
  }
}

TEST_CASE("duplicate keys are rejected with both lines", "[scene_loader]") {
  SECTION("in a section") {
    const SceneError e = error_of(minimal_with("  angle_deg: 20\n", "  angle_deg: 20\n  angle_deg: 25\n"));
    CHECK(e.key() == "chute.angle_deg");
    CHECK(e.line() == 3);
    CHECK(std::string(e.what()) == "scene.yaml:3: duplicate key 'chute.angle_deg' (first given at line 2)");
  }
  SECTION("a section twice") {
    const SceneError e = error_of(kMinimal + "chute:\n  gravity: 1\n");
    CHECK(e.key() == "chute");
    CHECK(e.line() == 8);
    CHECK_THAT(e.what(), Contains("scene.yaml:8: duplicate key 'chute' (first given at line 1)"));
  }
}

TEST_CASE("exactly one of steps and end_time", "[scene_loader]") {
  SECTION("both given") {
    const SceneError e = error_of(minimal_with("  steps: 1000\n", "  steps: 1000\n  end_time: 2\n"));
    CHECK(e.key() == "integration.end_time");
    CHECK(e.line() == 8);
    CHECK_THAT(e.what(),
               Contains("scene.yaml:8: integration.end_time = 2: integration.steps is also given (line 7)"));
    CHECK_THAT(e.what(), Contains("give exactly one of integration.steps and integration.end_time"));
  }
  SECTION("neither given") {
    const SceneError e = error_of(minimal_with("  steps: 1000\n", ""));
    CHECK(e.key() == "integration.steps");
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(),
               Contains("scene.yaml: missing required key: give exactly one of integration.steps and "
                        "integration.end_time"));
  }
  SECTION("end_time is converted to llround(end_time / dt) steps") {
    CHECK(load(minimal_with("  steps: 1000\n", "  end_time: 1.5\n")).scene.integration.steps == 1500);
    CHECK(load(minimal_with("  steps: 1000\n", "  end_time: 2.0004\n")).scene.integration.steps == 2000);
    CHECK(load(minimal_with("  steps: 1000\n", "  end_time: 2.0006\n")).scene.integration.steps == 2001);
    CHECK(load(minimal_with("  steps: 1000\n", "  end_time: 0\n")).scene.integration.steps == 0);
  }
  SECTION("the resolved YAML records steps and the end_time it came from") {
    const std::string resolved = load(minimal_with("  steps: 1000\n", "  end_time: 1.5\n")).resolved_yaml;
    CHECK_THAT(resolved, Contains("steps: 1500"));
    CHECK_THAT(resolved, Contains("# from end_time = 1.5 s"));
  }
  SECTION("end_time too long for the step counter") {
    const SceneError e = error_of(minimal_with("  steps: 1000\n", "  end_time: 1e300\n"));
    CHECK(e.key() == "integration.end_time");
    CHECK(e.line() == 7);
    CHECK_THAT(e.what(), Contains("more than a run can count"));
  }
}

TEST_CASE("an output's cadence in seconds or in steps", "[scene_loader]") {
  const std::string every = kMinimal + "output:\n  energy_every: 0.01\n  trajectory_every: 0.5\n";
  SECTION("seconds become the step interval, and the sample count stays when dt changes") {
    const chute::Scene at_1e3 = load(every, {"integration.end_time=150"}).scene;
    CHECK(at_1e3.output.energy_interval == 10);
    CHECK(at_1e3.output.trajectory_interval == 500);
    const chute::Scene at_5e5 = load(every, {"integration.end_time=150", "integration.dt=5e-5"}).scene;
    CHECK(at_5e5.output.energy_interval == 200);
    CHECK(at_5e5.output.trajectory_interval == 10000);
    CHECK(at_1e3.integration.steps / at_1e3.output.trajectory_interval ==
          at_5e5.integration.steps / at_5e5.output.trajectory_interval);
  }
  SECTION("0 turns the output off") {
    CHECK(load(kMinimal + "output:\n  trajectory_every: 0\n").scene.output.trajectory_interval == 0);
  }
  SECTION("both forms of one output in the file are named") {
    const SceneError e = error_of(kMinimal + "output:\n  trajectory_every: 0.5\n  trajectory_interval: 500\n");
    CHECK(e.key() == "output.trajectory_every");
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(), Contains("output.trajectory_interval is also given (line 10)"));
  }
  SECTION("both forms given by --set are named") {
    const SceneError e = error_of(kMinimal, {"output.energy_interval=10", "output.energy_every=0.01"});
    CHECK(e.key() == "output.energy_every");
    CHECK_THAT(e.what(), Contains("output.energy_interval is also given (--set)"));
  }
  SECTION("an override of one form replaces the other from the file") {
    CHECK(load(every, {"output.trajectory_interval=7"}).scene.output.trajectory_interval == 7);
    const std::string steps = kMinimal + "output:\n  trajectory_interval: 7\n";
    CHECK(load(steps, {"output.trajectory_every=0.5"}).scene.output.trajectory_interval == 500);
  }
  SECTION("a cadence that is not a whole number of steps is the nearest one, and at least one step") {
    CHECK(load(every, {"integration.dt=3e-5"}).scene.output.energy_interval == 333);
    CHECK(load(kMinimal + "output:\n  energy_every: 0.0004\n").scene.output.energy_interval == 1);
    const SceneError e = error_of(every, {"integration.dt=1e-300"});
    CHECK(e.key() == "output.energy_every");
    CHECK_THAT(e.what(), Contains("more than a run can count"));
  }
  SECTION("the resolved YAML holds the step interval and the seconds it came from, and loads back") {
    const chute::LoadedScene loaded = load(every);
    CHECK_THAT(loaded.resolved_yaml, Contains("trajectory_interval: 500  # from trajectory_every = 0.5 s: steps = llround(every / dt)"));
    const chute::Scene again = load(loaded.resolved_yaml).scene;
    CHECK(again.output.trajectory_interval == 500);
    CHECK(again.output.energy_interval == 10);
  }
}

TEST_CASE("set overrides", "[scene_loader]") {
  SECTION("replaces a value, adds a key, and is recorded") {
    const std::vector<std::string> sets{"chute.angle_deg=25", "particles.count=100", "bed.type=flat"};
    const chute::LoadedScene loaded = load(kMinimal, sets);
    CHECK(loaded.scene.chute.angle_deg == 25.0);
    CHECK(loaded.scene.particles.count == 100);
    CHECK(loaded.scene.bed.type == chute::BedType::flat);
    CHECK(loaded.overrides == sets);
    CHECK(loaded.verbatim_yaml == kMinimal);
    CHECK_THAT(loaded.resolved_yaml, Contains("angle_deg: 25"));
  }
  SECTION("applied in order: the last one wins") {
    CHECK(load(kMinimal, {"chute.angle_deg=25", "chute.angle_deg=-5"}).scene.chute.angle_deg == -5.0);
  }
  SECTION("repairs a bad value from the file") {
    CHECK(
        load(minimal_with("angle_deg: 20", "angle_deg: 95"), {"chute.angle_deg=30"}).scene.chute.angle_deg ==
        30.0);
  }
  SECTION("end_time from --set replaces steps from the file") {
    CHECK(load(kMinimal, {"integration.end_time=0.5"}).scene.integration.steps == 500);
  }
  SECTION("unknown key") {
    const SceneError e = error_of(kMinimal, {"chute.angel_deg=25"});
    CHECK(e.key() == "chute.angel_deg");
    CHECK(e.line() == 0);
    CHECK(std::string(e.what()) ==
          "--set chute.angel_deg=25: unknown key 'chute.angel_deg'; did you mean 'chute.angle_deg'?");
  }
  SECTION("a section is not a key") {
    const SceneError e = error_of(kMinimal, {"chute=25"});
    CHECK(e.key() == "chute");
    CHECK(e.line() == 0);
    CHECK_THAT(
        e.what(),
        Contains("--set chute=25: 'chute' is a section; set one of its keys (angle_deg, length_R, gravity)"));
  }
  SECTION("bad value") {
    const SceneError e = error_of(kMinimal, {"chute.angle_deg=95"});
    CHECK(e.key() == "chute.angle_deg");
    CHECK(e.line() == 0);
    CHECK(std::string(e.what()) ==
          "--set chute.angle_deg=95: out of range; valid: -90 < angle_deg < 90 (degrees)");
  }
  SECTION("value of the wrong type") {
    const SceneError e = error_of(kMinimal, {"integration.steps=many"});
    CHECK(e.key() == "integration.steps");
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("--set integration.steps=many: not a number"));
  }
  SECTION("value that is not YAML") {
    const SceneError e = error_of(kMinimal, {"chute.angle_deg=[1"});
    CHECK(e.key() == "chute.angle_deg");
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("--set chute.angle_deg=[1: not a YAML value"));
  }
  SECTION("no '='") {
    const SceneError e = error_of(kMinimal, {"chute.angle_deg"});
    CHECK(e.key().empty());
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("--set chute.angle_deg: expected dotted.key=value"));
  }
}

TEST_CASE("initial.file", "[scene_loader]") {
  const std::string file_start = kMinimal + "initial:\n  kind: file\n  file: start/pos.csv\n";

  SECTION("relative to the scene file's directory") {
    const TempDir dir("relative");
    const std::string scene_path = dir.write("scenes/run.yaml", file_start);
    const chute::LoadedScene loaded = chute::load_scene_file(scene_path);
    CHECK(loaded.scene.initial.kind == chute::InitialKind::file);
    CHECK(fs::path(loaded.scene.initial.file) ==
          (fs::absolute(dir.path) / "scenes/start/pos.csv").lexically_normal());
    CHECK(loaded.source_path == scene_path);
  }
  SECTION("relative to the current directory for text") {
    const chute::Scene s = load(file_start).scene;
    CHECK(fs::path(s.initial.file) == (fs::current_path() / "start/pos.csv").lexically_normal());
  }
  SECTION("an absolute path stays as it is") {
    const chute::Scene s = load(kMinimal + "initial:\n  kind: file\n  file: /data/start.csv\n").scene;
    CHECK(s.initial.file == "/data/start.csv");
  }
  SECTION("required with kind file") {
    const SceneError e = error_of(kMinimal + "initial:\n  kind: file\n");
    CHECK(e.key() == "initial.file");
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("missing key 'initial.file', required by initial.kind file (line 9)"));
  }
  SECTION("an error with kind lattice") {
    const SceneError e = error_of(kMinimal + "initial:\n  file: pos.csv\n");
    CHECK(e.key() == "initial.file");
    CHECK(e.line() == 9);
    CHECK_THAT(
        e.what(),
        Contains("scene.yaml:9: initial.file = pos.csv: not allowed with initial.kind lattice (default)"));
  }
}

TEST_CASE("rough bed needs radius_ratio < 0.8", "[scene_loader]") {
  const std::string rough = minimal_with("type: smooth", "type: rough\n  radius_ratio: 0.9");
  const SceneError e = error_of(rough);
  CHECK(e.key() == "bed.radius_ratio");
  CHECK(e.line() == 5);
  CHECK_THAT(e.what(),
             Contains("scene.yaml:5: bed.radius_ratio = 0.9: too large for bed.type rough (line 4)"));
  CHECK_THAT(e.what(), Contains("radius_ratio < 0.8, because the periodic fit of the rough bed needs "
                                "2*sqrt(R_S(R+R_S)) - R_S > 2 R_S"));

  CHECK(load(minimal_with("type: smooth", "type: rough\n  radius_ratio: 0.79")).scene.bed.radius_ratio ==
        0.79);
  CHECK(load(minimal_with("type: smooth", "type: smooth\n  radius_ratio: 0.9")).scene.bed.radius_ratio ==
        0.9);
}

TEST_CASE("the lattice must start clear of the bed", "[scene_loader]") {
  const std::string low_rows = kMinimal + "initial:\n  first_row_height_R: 1.6\n";
  const SceneError e = error_of(low_rows);
  CHECK(e.key() == "initial.first_row_height_R");
  CHECK(e.line() == 9);
  CHECK_THAT(
      e.what(),
      Contains("scene.yaml:9: initial.first_row_height_R = 1.6: the lowest lattice row can touch the bed"));
  CHECK_THAT(e.what(),
             Contains("first_row_height_R - disturbance_R = 1.55 is not > 1 + radius_ratio = 1.66"));
  CHECK_THAT(e.what(), Contains("the lowest row starts clear of the bed discs/wall"));

  // Without a bed, or with rows high enough, the same height is fine.
  CHECK(load(minimal_with("type: smooth", "type: none") + "initial:\n  first_row_height_R: 1.6\n")
            .scene.initial.first_row_height_R == 1.6);
  CHECK(load(kMinimal + "initial:\n  first_row_height_R: 1.72\n").scene.initial.first_row_height_R == 1.72);
}

TEST_CASE("the lattice disturbance must keep discs apart", "[scene_loader]") {
  const SceneError e = error_of(kMinimal + "initial:\n  spacing_R: 2.2\n  disturbance_R: 0.15\n");
  CHECK(e.key() == "initial.disturbance_R");
  CHECK(e.line() == 10);
  CHECK_THAT(e.what(),
             Contains("scene.yaml:10: initial.disturbance_R = 0.15: too large for spacing_R = 2.2 (line 9)"));
  CHECK_THAT(e.what(), Contains("(spacing_R - 2)/2 = 0.1"));
}

TEST_CASE("non-UTF-8 bytes are rejected with their line", "[scene_loader]") {
  SECTION("in text") {
    const SceneError e = error_of(kMinimal + "# caf\xe9\n");
    CHECK(e.key().empty());
    CHECK(e.line() == 8);
    CHECK_THAT(e.what(), Contains("scene.yaml:8: byte 0xe9 is not valid UTF-8"));
  }
  SECTION("in a file") {
    const TempDir dir("utf8");
    const std::string path = dir.write("bad.yaml", "chute:\n  angle_deg: 2\xff\n");
    const SceneError e = file_error_of(path);
    CHECK(e.line() == 2);
    CHECK_THAT(e.what(), Contains(path + ":2: byte 0xff is not valid UTF-8"));
  }
  SECTION("valid multi-byte UTF-8 is fine") {
    CHECK(load(kMinimal + "# Pöschel, α = 20°\n").scene.chute.angle_deg == 20.0);
  }
}

TEST_CASE("scene files: size limit and read failures", "[scene_loader]") {
  const TempDir dir("files");
  SECTION("over 1 MiB is rejected without parsing") {
    const std::string path = dir.write("big.yaml", kMinimal + "# " + std::string(1024 * 1024, 'x') + "\n");
    const SceneError e = file_error_of(path);
    CHECK(e.key().empty());
    CHECK(e.line() == 0);
    CHECK_THAT(e.what(), Contains("scene files are at most 1 MiB"));
  }
  SECTION("a missing file is an IoError") {
    CHECK_THROWS_AS(chute::load_scene_file((dir.path / "absent.yaml").string()), chute::IoError);
  }
  SECTION("a directory is an IoError") {
    CHECK_THROWS_AS(chute::load_scene_file(dir.path.string()), chute::IoError);
  }
  SECTION("a valid file loads, with messages naming the file") {
    const std::string path = dir.write("ok.yaml", kMinimal);
    CHECK(chute::load_scene_file(path).verbatim_yaml == kMinimal);
    const std::string bad = dir.write("bad.yaml", minimal_with("angle_deg: 20", "angle_deg: 95"));
    const SceneError e = file_error_of(bad);
    CHECK(e.line() == 2);
    CHECK_THAT(e.what(), Contains(bad + ":2: chute.angle_deg = 95: out of range"));
  }
}

TEST_CASE("the readings of the paper's open choices load, reload, and are refused where they read nothing",
          "[scene_loader]") {
  const std::string frictional = kMinimal +
                                 "effects:\n  normal_damping: true\n  friction: haff_werner\n"
                                 "  slip_velocity: as_printed\n  coulomb_cap: elastic_normal_force\n"
                                 "  lever_arm: radius\n";
  const chute::LoadedScene first = load(frictional, {"bed.friction=false", "bed.effective_mass=half_flow_mass"});
  CHECK(first.scene.effects.slip == chute::SlipReading::as_printed);
  CHECK(first.scene.effects.coulomb_cap == chute::CoulombCap::elastic_normal_force);
  CHECK(first.scene.effects.lever_arm == chute::LeverArm::radius);
  CHECK_FALSE(first.scene.bed.friction);
  CHECK(first.scene.bed.effective_mass == chute::BedEffectiveMass::half_flow_mass);
  const chute::LoadedScene second = load(first.resolved_yaml);
  check_same_scene(first.scene, second.scene);
  CHECK(second.resolved_yaml == first.resolved_yaml);

  CHECK_THAT(error_of(kMinimal, {"effects.normal_damping_while=closing"}).what(),
             Contains("--set effects.normal_damping_while=closing: has no damping to restrict"));
  CHECK_THAT(error_of(kMinimal, {"effects.slip_velocity=as_printed"}).what(),
             Contains("--set effects.slip_velocity=as_printed: reads the tangential law, which this scene does not have"));
  CHECK_THAT(error_of(kMinimal, {"effects.lever_arm=radius"}).what(), Contains("--set effects.lever_arm=radius: reads the"));
  CHECK_THAT(error_of(kMinimal, {"effects.coulomb_cap=sometimes"}).what(), Contains("total_normal_force"));
  CHECK_THAT(error_of(frictional, {"particles.radius={distribution: uniform, min: 8, max: 12}"}).what(),
             Contains("as_printed is eq. 6 with one radius R"));
  CHECK_THAT(error_of(kMinimal + "effects:\n  friction: cundall_strack\ncontact:\n  k_T: 10\n", {"bed.friction=false"}).what(),
             Contains("--set bed.friction=false: a frictionless bed is defined for effects.friction haff_werner"));
}

TEST_CASE("resolved_yaml loads back to the same scene", "[scene_loader]") {
  SECTION("full scene") {
    const chute::LoadedScene first = load(kFull);
    const chute::LoadedScene second = load(first.resolved_yaml);
    check_same_scene(first.scene, second.scene);
    CHECK(second.resolved_yaml == first.resolved_yaml);
  }
  SECTION("defaults, end_time and a file start") {
    const chute::LoadedScene first = load(minimal_with("  steps: 1000\n", "  end_time: 3.25\n") +
                                              "initial:\n  kind: file\n  file: \"a b: c.csv\"\n",
                                          {"contact.mu=0.1", "integration.dt=0.0007"});
    const chute::LoadedScene second = load(first.resolved_yaml);
    check_same_scene(first.scene, second.scene);
    CHECK(second.scene.integration.steps == 4643);  // llround(3.25 / 0.0007) = llround(4642.86)
    CHECK(second.scene.contact.mu == 0.1);
  }
  SECTION("every key appears, in schema order") {
    const std::string resolved = load(kMinimal).resolved_yaml;
    const std::vector<std::string> in_order{"chute:",
                                            "angle_deg:",
                                            "length_R:",
                                            "gravity:",
                                            "bed:",
                                            "type:",
                                            "radius_ratio:",
                                            "effective_mass:",
                                            "particles:",
                                            "count:",
                                            "radius:",
                                            "mass:",
                                            "inertia_factor:",
                                            "contact:",
                                            "k_N:",
                                            "gamma_N:",
                                            "gamma_S:",
                                            "mu:",
                                            "effects:",
                                            "normal_damping:",
                                            "clamp_normal_force:",
                                            "friction:",
                                            "rotation:",
                                            "gravity:",
                                            "initial:",
                                            "kind:",
                                            "spacing_R:",
                                            "disturbance_R:",
                                            "first_row_height_R:",
                                            "integration:",
                                            "integrator:",
                                            "dt:",
                                            "steps:",
                                            "output:",
                                            "energy_interval:",
                                            "trajectory_interval:",
                                            "flush_interval:",
                                            "seed:"};
    std::size_t position = 0;
    for (const auto& key : in_order) {
      const auto found = resolved.find(key, position);
      INFO(key);
      REQUIRE(found != std::string::npos);
      position = found + key.size();
    }
    CHECK_THAT(resolved, Contains("integrator: gear-3/16"));
  }
}

TEST_CASE("to_string names every enumerator", "[scene_loader]") {
  CHECK(chute::to_string(chute::BedType::smooth) == "smooth");
  CHECK(chute::to_string(chute::BedType::rough) == "rough");
  CHECK(chute::to_string(chute::BedType::flat) == "flat");
  CHECK(chute::to_string(chute::BedType::none) == "none");
  CHECK(chute::to_string(chute::BedEffectiveMass::same_as_flow) == "same_as_flow");
  CHECK(chute::to_string(chute::BedEffectiveMass::infinite_mass) == "infinite_mass");
  CHECK(chute::to_string(chute::FrictionLaw::none) == "none");
  CHECK(chute::to_string(chute::FrictionLaw::haff_werner) == "haff_werner");
  CHECK(chute::to_string(chute::IntegratorKind::gear_3_16) == "gear-3/16");
  CHECK(chute::to_string(chute::IntegratorKind::gear_3_20) == "gear-3/20");
  CHECK(chute::to_string(chute::IntegratorKind::velocity_verlet) == "velocity-verlet");
  CHECK(chute::to_string(chute::InitialKind::lattice) == "lattice");
  CHECK(chute::to_string(chute::InitialKind::file) == "file");
}

TEST_CASE("describe_schema lists every key once", "[scene_loader]") {
  const std::string schema = chute::describe_schema();
  CHECK(std::count(schema.begin(), schema.end(), '\n') == 76);  // 74 keys
  CHECK_THAT(schema, Contains("chute.angle_deg"));
  CHECK_THAT(schema, Contains("-90 < angle_deg < 90"));
  CHECK_THAT(schema, Contains("integration.end_time"));
  CHECK_THAT(schema, Contains("default gear-3/16"));
  CHECK_THAT(schema, Contains("N/m^1.5"));
  CHECK_THAT(schema, Contains("required"));
  CHECK_THAT(schema, Contains("seed"));
  CHECK_THAT(schema, Contains("coarse_grain.kernel"));
  CHECK_THAT(schema, Contains("one of heaviside, gaussian, lucy"));
  CHECK_THAT(schema, Contains("contacts.interval"));
}

TEST_CASE("observer keys are read and their cross-key rules name the key", "[scene_loader]") {
  const chute::Scene full = load(kFull).scene;
  CHECK(full.profiles.interval == 20);
  CHECK(full.profiles.average == 3);
  CHECK(full.profiles.bin_width_R == 0.5);
  CHECK(full.clusters.lambda == 2.5);
  CHECK(full.clusters.min_steps == 300);
  CHECK(full.clusters.check_interval == 5);
  CHECK(full.regime.kink_min_sharpness == 3);
  CHECK(full.regime.steady_window == 7);
  const chute::Scene defaults = load(kMinimal).scene;
  CHECK(defaults.profiles.interval == 0);  // every observer is off unless asked
  CHECK(defaults.clusters.interval == 0);
  CHECK_FALSE(defaults.regime.detect_kink);
  CHECK(defaults.regime.steady_tolerance == 0);

  const SceneError off_grid = error_of(kMinimal + "clusters:\n  interval: 15\n  check_interval: 10\n");
  CHECK(off_grid.key() == "clusters.interval");
  CHECK_THAT(off_grid.what(), Contains("is not a multiple of clusters.check_interval = 10"));
  const SceneError profile_grid =
      error_of(kMinimal + "clusters:\n  interval: 20\n  check_interval: 10\nprofiles:\n  interval: 5\n");
  CHECK(profile_grid.key() == "profiles.interval");
  const SceneError no_energy = error_of(kMinimal + "output:\n  energy_interval: 0\nregime:\n  detect_kink: true\n");
  CHECK(no_energy.key() == "regime.detect_kink");
  CHECK_THAT(no_energy.what(), Contains("valid: output.energy_interval > 0"));
  const SceneError stop = error_of(kMinimal + "regime:\n  stop_at_steady: true\n");
  CHECK(stop.key() == "regime.stop_at_steady");
  const SceneError bins = error_of(kMinimal + "profiles:\n  bin_width_R: 0.0001\n");
  CHECK(bins.key() == "profiles.bin_width_R");
  CHECK_THAT(bins.what(), Contains("800000 bins"));
}

TEST_CASE("effects are off unless asked and rotation follows friction", "[scene_loader]") {
  const chute::Scene none = load(kMinimal).scene;
  CHECK_FALSE(none.effects.normal_damping);
  CHECK_FALSE(none.effects.clamp_normal_force);
  CHECK(none.effects.friction == chute::FrictionLaw::none);
  CHECK_FALSE(none.effects.rotation);
  CHECK_FALSE(none.effects.gravity);
  const chute::Scene rough = load(kMinimal + "effects:\n  friction: haff_werner\n").scene;
  CHECK(rough.effects.rotation);  // follows friction
  CHECK_THAT(load(kMinimal + "effects:\n  friction: haff_werner\n").resolved_yaml, Contains("rotation: true"));

  const SceneError spin = error_of(kMinimal + "effects:\n  rotation: true\n");
  CHECK(spin.key() == "effects.rotation");
  CHECK_THAT(spin.what(), Contains("nothing could spin a disc without a tangential force"));
  const SceneError stuck = error_of(kMinimal + "effects:\n  friction: haff_werner\n  rotation: false\n");
  CHECK(stuck.key() == "effects.rotation");
  CHECK_THAT(stuck.what(), Contains("frictional discs must rotate"));
  const SceneError clamp = error_of(kMinimal + "effects:\n  clamp_normal_force: true\n");
  CHECK(clamp.key() == "effects.clamp_normal_force");
  CHECK_THAT(clamp.what(), Contains("without effects.normal_damping"));
  // The keys' old home is not silently accepted: the error names the new one.
  const SceneError moved = error_of(kMinimal + "contact:\n  friction: none\n");
  CHECK(moved.key() == "contact.friction");
  CHECK_THAT(moved.what(), Contains("effects.friction"));
}

TEST_CASE("contact.normal_law takes the registered laws' names only", "[scene_loader]") {
  CHECK(load("chute:\n  angle_deg: 20\nbed:\n  type: smooth\nintegration:\n  dt: 1e-4\n  steps: 1\n").scene.contact.normal_law ==
        "hertz");
  const SceneError e = error_of("chute:\n  angle_deg: 20\nbed:\n  type: smooth\ncontact:\n  normal_law: hooke\n"
                                "integration:\n  dt: 1e-4\n  steps: 1\n");
  CHECK(e.key() == "contact.normal_law");
  CHECK(e.line() == 6);
  CHECK_THAT(e.what(), Contains("hertz"));
  CHECK_THAT(e.what(), Contains("hooke"));
}

TEST_CASE("contact models: a conflicting or missing constant is named with its line and the valid form",
          "[scene_loader]") {
  // Each case: the contact and effects sections, the key the error must name, its line in the
  // file (kMinimal's 7 lines come first), and words of the valid form.
  struct Case {
    std::string sections, key;
    int line;
    std::string valid;
  };
  const std::vector<Case> cases = {
      {"contact:\n  normal_law: linear\n", "contact.normal_law", 9, "contact.k_N > 0 (N/m)"},
      {"contact:\n  normal_law: hertz_tsuji\n  k_N: 100\n", "contact.normal_law", 9, "contact.restitution in (0, 1]"},
      {"contact:\n  normal_law: hertz_tsuji\n  restitution: 0.8\n  k_N: 100\n  gamma_N: 5\n"
       "effects:\n  normal_damping: true\n",
       "contact.gamma_N", 12, "leave gamma_N out"},
      {"contact:\n  restitution: 0.8\n  gamma_N: 5\n  impact_speed: 1\neffects:\n  normal_damping: true\n",
       "contact.gamma_N", 10, "one of them"},
      {"contact:\n  normal_law: linear\n  restitution: 0.8\n  contact_time: 0.01\n  k_N: 100\n"
       "effects:\n  normal_damping: true\n",
       "contact.k_N", 12, "one of them"},
      {"contact:\n  normal_law: linear\n  restitution: 0.8\n  contact_time: 0.01\n  impact_speed: 2\n"
       "effects:\n  normal_damping: true\n",
       "contact.impact_speed", 12, "leave it out"},
      {"contact:\n  restitution: 0.8\n  impact_speed: 1\n", "contact.restitution", 9, "effects.normal_damping: true"},
      {"contact:\n  k_T: 10\neffects:\n  friction: haff_werner\n", "contact.k_T", 9, "cundall_strack"},
      {"effects:\n  friction: cundall_strack\n", "effects.friction", 9, "contact.k_T > 0"},
      {"contact:\n  k_T: 10\n  gamma_S: 5\neffects:\n  friction: cundall_strack\n", "contact.gamma_S", 10,
       "contact.gamma_T"},
      {"effects:\n  rolling_resistance: constant_torque\n", "effects.rolling_resistance", 9, "effects.friction"},
      {"contact:\n  mu_R: 0.1\neffects:\n  friction: haff_werner\n  rolling_resistance: viscous\n", "contact.mu_R", 9,
       "constant_torque"},
  };
  for (const Case& c : cases) {
    INFO(c.sections);
    const SceneError e = error_of(kMinimal + c.sections);
    CHECK(e.key() == c.key);
    CHECK(e.line() == c.line);
    CHECK_THAT(e.what(), Contains(c.valid));
  }
  SECTION("the split method refuses a law with history, naming the integrator and the choices") {
    const SceneError e = error_of(kMinimal + "contact:\n  k_T: 10\neffects:\n  friction: cundall_strack\n",
                                  {"integration.integrator=verlet-exact-damping"});
    CHECK(e.key() == "integration.integrator");
    CHECK_THAT(e.what(), Contains("velocity-verlet, gear-3/16 or gear-3/20"));
  }
  SECTION("the physical form reloads from the resolved scene to the same constants") {
    const std::string scene = kMinimal +
                              "contact:\n  normal_law: hertz_tsuji\n  restitution: 0.7\n  contact_time: 0.002\n"
                              "  impact_speed: 3\neffects:\n  normal_damping: true\n";
    const chute::LoadedScene first = chute::load_scene_text(scene, "first.yaml");
    const chute::LoadedScene again = chute::load_scene_text(first.resolved_yaml, "resolved.yaml");
    CHECK(again.scene.contact.k_N == first.scene.contact.k_N);
    CHECK(again.scene.contact.alpha == first.scene.contact.alpha);
    CHECK(again.resolved_yaml == first.resolved_yaml);
    CHECK_THAT(first.resolved_yaml, Contains("resolved: k_N = "));
  }
}
