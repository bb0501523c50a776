// chute-sim command line. The only translation unit that knows CLI11; library errors arrive
// here as exceptions and leave as a message on stderr and a documented exit code.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "setup/derived.hpp"
#include "run/engine.hpp"
#include "core/errors.hpp"
#include "scene/scene_loader.hpp"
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
    if (first_step_ < 0) first_step_ = step;  // a resumed run starts past 0
    const double wall = std::chrono::duration<double>(clock::now() - start_).count();
    const double rate = wall > 0 ? static_cast<double>(step - first_step_) / wall : 0;
    const double eta = rate > 0 ? static_cast<double>(total - step) / rate : 0;
    std::fprintf(stderr, "\rstep %ld/%ld (%.1f%%)  %.0f steps/s  ETA %s   ", step, total,
                 100.0 * static_cast<double>(step) / static_cast<double>(std::max(total, 1L)), rate,
                 format_seconds(eta).c_str());
    if (dt_ > 0) std::fprintf(stderr, "t = %.4g s   ", static_cast<double>(step) * dt_);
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
  long first_step_ = -1;
};

std::string default_output_path(const std::string& scene_path) {
  return std::filesystem::path(scene_path).stem().string() + ".h5";
}

// `resume`: the file of an interrupted run to continue (then there is no scene argument).
int run_command(const std::string& scene_path, const std::vector<std::string>& overrides,
                std::string output, bool overwrite, bool quiet, int threads, const std::string& resume) {
  chute::RunOptions options;
  options.threads = threads;
  options.stop_requested = &g_stop;
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  ProgressLine progress(0, !quiet && isatty(STDERR_FILENO));  // dt unknown before a resume reads it
  options.progress = [&](long step, long total) { progress.update(step, total); };
  options.warn = [](const std::string& message) { std::fprintf(stderr, "\nchute-sim: warning: %s\n", message.c_str()); };
  chute::RunSummary summary;
  long particles = 0;
  if (!resume.empty()) {
    summary = chute::resume_run(resume, options);
    particles = static_cast<long>(summary.particles);
  } else {
    const chute::LoadedScene loaded = chute::load_scene_file(scene_path, overrides);
    if (output.empty()) output = default_output_path(scene_path);
    options.output_path = output;
    options.overwrite = overwrite;
    progress = ProgressLine(loaded.scene.integration.dt, !quiet && isatty(STDERR_FILENO));
    summary = chute::run_scene(loaded, options);
    particles = static_cast<long>(summary.particles);  // the file's row count for a file start
  }
  progress.update(summary.steps_done, summary.total_steps);
  const long done = summary.steps_done - summary.first_step;
  const double rate = summary.wall_seconds > 0 ? static_cast<double>(done) / summary.wall_seconds : 0;
  std::printf("%s: %ld steps in %.2f s (%.0f steps/s, %.3g particle-steps/s), kernel %s\n", summary.status.c_str(),
              done, summary.wall_seconds, rate, rate * static_cast<double>(particles), summary.kernel.c_str());
  if (summary.first_step > 0) std::printf("resumed at step %ld, now at step %ld\n", summary.first_step, summary.steps_done);
  if (done > 0 && summary.neighbour_builds > 0)
    std::printf("neighbour list: built %ld times, every %.0f steps on average\n", summary.neighbour_builds,
                static_cast<double>(done) / static_cast<double>(summary.neighbour_builds));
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
  std::string resume;
  CLI::Option* scene_option = run->add_option("scene", scene_path, "Scene file (YAML)");
  CLI::Option* output_option = run->add_option("-o,--output", output, "Output HDF5 file (default: <scene stem>.h5 here)");
  run->add_option("--set", overrides,
                  "Override a scene key, e.g. --set chute.angle_deg=25 (repeatable)")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  CLI::Option* overwrite_option = run->add_flag("--overwrite", overwrite, "Replace an existing output file");
  run->add_flag("-q,--quiet", quiet, "No progress line");
  run->add_option("--threads", threads, "OpenMP threads for the pair forces (Gear, Verlet); any count gives byte-identical output")
      ->check(CLI::Range(1, 256));
  run->add_option("--resume", resume,
                  "Continue the interrupted run in this output file from its last checkpoint (the scene is the "
                  "one stored in the file; byte-identical to an uninterrupted run)")
      ->type_name("OUT.h5")
      ->excludes(scene_option)
      ->excludes(output_option)
      ->excludes(overwrite_option);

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
    if (run->parsed()) {
      if (resume.empty() && scene_path.empty()) {
        std::fprintf(stderr, "chute-sim run: a scene file is required (or --resume OUT.h5)\n");
        return chute::kExitUsage;
      }
      if (!resume.empty() && !overrides.empty()) {
        std::fprintf(stderr, "chute-sim run: --set cannot change a resumed run (its scene is stored in the file)\n");
        return chute::kExitUsage;
      }
      return run_command(scene_path, overrides, output, overwrite, quiet, threads, resume);
    }
    if (list_keys) {
      std::fputs(chute::describe_schema().c_str(), stdout);
      return chute::kExitOk;
    }
    if (scene_path.empty()) {
      std::fprintf(stderr, "chute-sim check: a scene file is required (or --keys)\n");
      return chute::kExitUsage;
    }
    return check_command(scene_path, overrides, tolerance);
  } catch (const chute::UsageError& e) {
    std::fprintf(stderr, "chute-sim: %s\n", e.what());
    return chute::kExitUsage;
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
