// chute-sim command line. The only translation unit that knows CLI11; library errors arrive
// here as exceptions and leave as a message on stderr and a documented exit code.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "derived.hpp"
#include "engine.hpp"
#include "errors.hpp"
#include "scene_loader.hpp"
#include "version.hpp"

namespace {

std::atomic<bool> g_stop{false};
extern "C" void request_stop(int) { g_stop.store(true); }

std::string format_seconds(double s) {
  char buf[32];
  if (s < 100) std::snprintf(buf, sizeof buf, "%.0f s", s);
  else if (s < 6000) std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  else std::snprintf(buf, sizeof buf, "%.1f h", s / 3600);
  return buf;
}

// One line on stderr, rewritten in place: step, simulated time, speed, ETA.
class ProgressLine {
 public:
  ProgressLine(double dt, bool enabled) : dt_(dt), enabled_(enabled), start_(clock::now()) {}
  void update(long step, long total) {
    if (!enabled_) return;
    const double wall = std::chrono::duration<double>(clock::now() - start_).count();
    const double rate = wall > 0 ? static_cast<double>(step) / wall : 0;
    const double eta = rate > 0 ? static_cast<double>(total - step) / rate : 0;
    std::fprintf(stderr, "\rstep %ld/%ld (%.1f%%)  t = %.4g s  %.0f steps/s  ETA %s   ", step, total,
                 100.0 * static_cast<double>(step) / static_cast<double>(std::max(total, 1L)),
                 static_cast<double>(step) * dt_, rate, format_seconds(eta).c_str());
    shown_ = true;
  }
  ~ProgressLine() {
    if (shown_) std::fputc('\n', stderr);
  }

 private:
  using clock = std::chrono::steady_clock;
  double dt_;
  bool enabled_;
  clock::time_point start_;
  bool shown_ = false;
};

std::string default_output_path(const std::string& scene_path) {
  return std::filesystem::path(scene_path).stem().string() + ".h5";
}

int run_command(const std::string& scene_path, const std::vector<std::string>& overrides,
                std::string output, bool overwrite, bool quiet, int threads) {
  const chute::LoadedScene loaded = chute::load_scene_file(scene_path, overrides);
  if (output.empty()) output = default_output_path(scene_path);
  chute::RunOptions options;
  options.output_path = output;
  options.overwrite = overwrite;
  options.threads = threads;
  options.stop_requested = &g_stop;
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  ProgressLine progress(loaded.scene.integration.dt, !quiet && isatty(STDERR_FILENO));
  options.progress = [&](long step, long total) { progress.update(step, total); };
  options.warn = [](const std::string& message) { std::fprintf(stderr, "\nchute-sim: warning: %s\n", message.c_str()); };
  const chute::RunSummary summary = chute::run_scene(loaded, options);
  progress.update(summary.steps_done, loaded.scene.integration.steps);
  const double rate = summary.wall_seconds > 0 ? static_cast<double>(summary.steps_done) / summary.wall_seconds : 0;
  std::printf("%s: %ld steps in %.2f s (%.0f steps/s, %.3g particle-steps/s), kernel %s\n",
              summary.status.c_str(), summary.steps_done, summary.wall_seconds, rate,
              rate * static_cast<double>(loaded.scene.particles.count), summary.kernel.c_str());
  std::printf("output: %s\n", summary.output_path.c_str());
  return summary.status == "completed" || summary.status == "steady_state" ? chute::kExitOk : chute::kExitInterrupted;
}

int check_command(const std::string& scene_path, const std::vector<std::string>& overrides, double tolerance) {
  const chute::LoadedScene loaded = chute::load_scene_file(scene_path, overrides);
  const chute::DerivedQuantities q = chute::derive_quantities(loaded.scene);
  std::printf("%s: valid scene\n%s", scene_path.c_str(),
              chute::format_derived(q, loaded.scene, tolerance).c_str());
  return chute::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"chute-sim: 2D molecular dynamics of granular flow down an inclined chute "
               "(after T. Poeschel, J. Phys. I France 3, 1993).\n"
               "Exit codes: 0 ok, 1 usage, 2 bad scene, 3 numerical failure, 4 I/O failure, "
               "5 interrupted."};
  app.set_version_flag("--version", chute::kProgramVersion);
  app.require_subcommand(1);

  std::string scene_path, output;
  std::vector<std::string> overrides;
  bool overwrite = false, quiet = false, list_keys = false;
  int threads = 1;
  double tolerance = 0.01;

  CLI::App* run = app.add_subcommand("run", "Integrate a scene and write its HDF5 file");
  run->add_option("scene", scene_path, "Scene file (YAML)")->required();
  run->add_option("-o,--output", output, "Output HDF5 file (default: <scene stem>.h5 here)");
  run->add_option("--set", overrides,
                  "Override a scene key, e.g. --set chute.angle_deg=25 (repeatable)")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  run->add_flag("--overwrite", overwrite, "Replace an existing output file");
  run->add_flag("-q,--quiet", quiet, "No progress line");
  run->add_option("--threads", threads, "OpenMP threads for the pair forces (Gear, Verlet); any count gives byte-identical output")
      ->check(CLI::Range(1, 256));

  CLI::App* check = app.add_subcommand(
      "check", "Validate a scene without running it and print its derived quantities");
  check->add_option("scene", scene_path, "Scene file (YAML)");
  check->add_option("--set", overrides, "Override a scene key (repeatable)")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  check->add_flag("--keys", list_keys, "List every scene key with its unit, default and range");
  check->add_option("--tolerance", tolerance,
                    "Warn when the expected relative restitution error exceeds this (default 0.01)")
      ->check(CLI::PositiveNumber);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? chute::kExitOk : chute::kExitUsage;
  }

  try {
    if (run->parsed()) return run_command(scene_path, overrides, output, overwrite, quiet, threads);
    if (list_keys) {
      std::fputs(chute::describe_schema().c_str(), stdout);
      return chute::kExitOk;
    }
    if (scene_path.empty()) {
      std::fprintf(stderr, "chute-sim check: a scene file is required (or --keys)\n");
      return chute::kExitUsage;
    }
    return check_command(scene_path, overrides, tolerance);
  } catch (const chute::SceneError& e) {
    std::fprintf(stderr, "chute-sim: bad scene: %s\n", e.what());
    return chute::kExitBadScene;
  } catch (const chute::NumericalFailure& e) {
    std::fprintf(stderr, "\nchute-sim: numerical failure at step %ld: %s\n", e.step(), e.what());
    return chute::kExitNumericalFailure;
  } catch (const chute::IoError& e) {
    std::fprintf(stderr, "chute-sim: I/O failure: %s\n", e.what());
    return chute::kExitIoFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chute-sim: internal error (please report it with the scene): %s\n", e.what());
    return chute::kExitInternal;
  }
}
