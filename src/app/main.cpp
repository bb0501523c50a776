// chute-sim command line. The only translation unit that knows CLI11; library errors arrive
// here as exceptions and leave as a message on stderr and a documented exit code.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "setup/contact_summary.hpp"
#include "setup/derived.hpp"
#include "core/kinds.hpp"
#include "io/frame_export.hpp"
#include "io/run_reader.hpp"
#include "io/xdmf_writer.hpp"
#include "run/coarse_grain_run.hpp"
#include "run/run_driver.hpp"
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

// One line on stderr, rewritten in place: step, simulated time, speed, ETA. The speed and the ETA
// are left out until the run has stepped for a while: a rate from no steps would read 0.
class ProgressLine {
 public:
  explicit ProgressLine(bool enabled) : enabled_(enabled) {}
  void set_dt(double dt) { dt_ = dt; }
  void update(const chute::Progress& p) {
    if (!enabled_) return;
    const long done = p.step - p.first_step;
    const double rate = p.stepping_seconds > 0 ? static_cast<double>(done) / p.stepping_seconds : 0;
    std::fprintf(stderr, "\rstep %ld/%ld (%.1f%%)", p.step, p.total_steps,
                 100.0 * static_cast<double>(p.step) / static_cast<double>(std::max(p.total_steps, 1L)));
    if (dt_ > 0) std::fprintf(stderr, "  t = %.4g s", static_cast<double>(p.step) * dt_);
    if (done > 0 && rate > 0)
      std::fprintf(stderr, "  %.0f steps/s  ETA %s", rate,
                   format_seconds(static_cast<double>(p.total_steps - p.step) / rate).c_str());
    std::fputs("   ", stderr);
    shown_ = true;
  }
  // Ends the line, so that what follows starts on a line of its own.
  void end() {
    if (shown_) std::fputc('\n', stderr);
    shown_ = false;
  }
  ~ProgressLine() { end(); }

 private:
  double dt_ = 0;
  bool enabled_;
  bool shown_ = false;
};

std::string default_output_path(const std::string& scene_path) {
  return std::filesystem::path(scene_path).stem().string() + ".h5";
}

// `resume`: the file of an interrupted run to continue (then there is no scene argument).
// `quiet`: nothing on stdout and no progress line; warnings and errors still go to stderr.
int run_command(const std::string& scene_path, const std::vector<std::string>& overrides,
                std::string output, bool overwrite, bool quiet, int threads, const std::string& resume) {
  chute::RunOptions options;
  options.threads = threads;
  options.stop_requested = &g_stop;
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  ProgressLine progress(!quiet && isatty(STDERR_FILENO));
  options.progress = [&](const chute::Progress& p) { progress.update(p); };
  options.warn = [&](const std::string& message) {
    progress.end();
    std::fprintf(stderr, "chute-sim: warning: %s\n", message.c_str());
  };
  chute::RunSummary summary;
  if (!resume.empty()) {
    summary = chute::resume_run(resume, options);
  } else {
    const chute::LoadedScene loaded = chute::load_scene_file(scene_path, overrides);
    if (output.empty()) output = default_output_path(scene_path);
    options.output_path = output;
    options.overwrite = overwrite;
    progress.set_dt(loaded.scene.integration.dt);
    summary = chute::run_scene(loaded, options);
  }
  progress.end();
  const int code = chute::finished_normally(summary.status) ? chute::kExitOk : chute::kExitInterrupted;
  if (quiet) return code;
  const long done = summary.steps_done - summary.first_step;
  const double rate = summary.wall_seconds > 0 ? static_cast<double>(done) / summary.wall_seconds : 0;
  const auto particles = static_cast<double>(summary.particles);  // the file's row count for a file start
  std::printf("%s: %ld steps in %.2f s (%.0f steps/s, %.3g particle-steps/s), kernel %s\n",
              std::string(chute::name_of(summary.status)).c_str(), done, summary.wall_seconds, rate, rate * particles,
              summary.kernel.c_str());
  if (summary.first_step > 0) std::printf("resumed at step %ld, now at step %ld\n", summary.first_step, summary.steps_done);
  if (done > 0 && summary.neighbour_builds > 0)
    std::printf("neighbour list: built %ld times, every %.0f steps on average\n", summary.neighbour_builds,
                static_cast<double>(done) / static_cast<double>(summary.neighbour_builds));
  std::printf("output: %s\n", summary.output_path.c_str());
  return code;
}

// `verify`: reads every row of every time series back (each chunk carries a checksum) and the
// checkpoints, and says what is damaged. Exit 0 when nothing is, 4 otherwise.
int verify_command(const std::string& path) {
  const chute::StoredRun run = chute::read_stored_run(path);
  const chute::FileCheck check = chute::check_every_series(path);
  std::printf("%s: run status %s at step %ld (%s)\n", path.c_str(), run.status.c_str(), run.last_step,
              run.message.c_str());
  if (run.checkpoints.empty()) std::printf("checkpoints: none intact\n");
  for (const chute::CheckpointRecord& c : run.checkpoints)
    std::printf("checkpoint: slot %d at step %ld, checksum holds\n", c.slot, c.step);
  bool foreign = false;
  for (const chute::SlotTrouble& t : run.slot_troubles) {
    std::printf("%s\n", t.why.c_str());
    foreign = foreign || t.kind == chute::SlotTrouble::Kind::foreign;
  }
  std::printf("time series: %zu datasets, %zu rows read back\n", check.datasets, check.rows);
  if (!check.damaged.empty()) std::printf("damaged: %s\n", chute::describe_damage(check.damaged).c_str());
  if (foreign || !check.damaged.empty()) return chute::kExitIoFailure;
  std::printf("no damage found\n");
  return chute::kExitOk;
}

// `export`: the run's trajectory for viewers, read one frame at a time. --xdmf writes the XDMF
// sidecar (ParaView), --format extxyz | lammps-dump a text trajectory (OVITO). A file that is not
// a chute-sim run is exit 2, an unreadable one exit 4.
int export_command(const std::string& path, bool xdmf, std::string format, std::string output, bool overwrite,
                   bool quiet, double height) {
  if (format == "xdmf") xdmf = true, format.clear();
  if (xdmf && !format.empty()) {
    std::fprintf(stderr, "chute-sim export: give --xdmf or --format %s, not both\n", format.c_str());
    return chute::kExitUsage;
  }
  if (!xdmf && format.empty()) {
    std::fprintf(stderr, "chute-sim export: say what to write: --xdmf (ParaView), --format extxyz or --format "
                         "lammps-dump (OVITO)\n");
    return chute::kExitUsage;
  }
  const bool show = !quiet && isatty(STDERR_FILENO);
  bool shown = false;
  auto progress = [&](std::size_t done, std::size_t total) {
    if (!show) return;
    std::fprintf(stderr, "\rexport: frame %zu/%zu", done, total);
    shown = true;
  };
  auto end_line = [&] {
    if (shown) std::fputc('\n', stderr);
    shown = false;
  };
  try {
    if (xdmf) {
      chute::XdmfOptions options;
      options.xdmf_path = output;
      options.progress = progress;
      const chute::XdmfSidecar s = chute::write_xdmf_sidecar(path, options);
      end_line();
      if (!quiet)
        std::printf("wrote %s: %zu frames of %zu flowing and %zu bed discs%s (its data: %s); open it in ParaView\n",
                    s.paths.xdmf.c_str(), s.frames, s.discs, s.bed_discs, s.clusters ? ", with cluster ids" : "",
                    s.paths.data.c_str());
      return chute::kExitOk;
    }
    chute::TextExportOptions options;
    options.format = format == "extxyz" ? chute::TextFormat::extxyz : chute::TextFormat::lammps_dump;
    options.output = output.empty() ? std::filesystem::path(path).replace_extension(format == "extxyz" ? ".extxyz" : ".lammpstrj").string()
                                    : output;
    options.overwrite = overwrite;
    options.height = height;
    options.progress = progress;
    const chute::TextExportSummary s = chute::export_text(path, options);
    end_line();
    if (!quiet)
      std::printf("wrote %s: %zu frames of %zu flowing and %zu bed discs (cell x 0 .. L, y %.6g .. %.6g m); open it in "
                  "OVITO\n",
                  s.output.c_str(), s.frames, s.discs, s.bed_discs, s.y_min, s.y_min + s.height);
    return chute::kExitOk;
  } catch (const chute::NotARunError& e) {
    end_line();
    std::fprintf(stderr, "chute-sim export: %s\n", e.what());
    return chute::kExitBadScene;
  } catch (...) {
    end_line();
    throw;
  }
}

// `cg`: the coarse-grained fields of a stored run's frames, in a file of their own. A file that is
// not a chute-sim run is exit 2; interrupted by a signal, exit 5 with the records so far.
int cg_command(chute::CgRunOptions options, bool quiet) {
  if (options.output.empty())
    options.output = std::filesystem::path(options.input).replace_extension("").string() + ".cg.h5";
  const bool show = !quiet && isatty(STDERR_FILENO);
  bool shown = false;
  options.progress = [&](std::size_t done, std::size_t total) {
    if (!show) return;
    std::fprintf(stderr, "\rcg: frame %zu/%zu", done, total);
    shown = true;
  };
  options.stop_requested = &g_stop;
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  try {
    const chute::CgRunSummary s = chute::coarse_grain_run(options);
    if (shown) std::fputc('\n', stderr);
    if (!quiet)
      std::printf("wrote %s: %ld records of %zu bins (%s kernel) from %zu frames%s; per frame: contacts %.3g s, "
                  "fields %.3g s\n",
                  options.output.c_str(), s.records, s.bins, s.kernel.c_str(), s.frames,
                  s.interrupted ? "; interrupted" : "", s.contact_seconds / static_cast<double>(std::max<std::size_t>(1, s.frames)),
                  s.field_seconds / static_cast<double>(std::max<std::size_t>(1, s.frames)));
    return s.interrupted ? chute::kExitInterrupted : chute::kExitOk;
  } catch (const chute::NotARunError& e) {
    if (shown) std::fputc('\n', stderr);
    std::fprintf(stderr, "chute-sim cg: %s\n", e.what());
    return chute::kExitBadScene;
  } catch (...) {
    if (shown) std::fputc('\n', stderr);
    throw;
  }
}

int check_command(const std::string& scene_path, const std::vector<std::string>& overrides, double tolerance) {
  const chute::LoadedScene loaded = chute::load_scene_file(scene_path, overrides);
  const chute::DerivedQuantities q = chute::derive_quantities(loaded.scene);
  std::printf("%s: valid scene\n%s%s", scene_path.c_str(), chute::format_contact_law(loaded.scene).c_str(),
              chute::format_derived(q, loaded.scene, tolerance).c_str());
  return chute::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"chute-sim: 2D molecular dynamics of granular flow down an inclined chute "
               "(after T. Poeschel, J. Phys. I France 3, 1993).\n"
               "Exit codes: 0 ok, 1 usage, 2 bad scene, 3 numerical failure, 4 I/O failure, "
               "5 interrupted, 70 internal error."};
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
  run->add_flag("-q,--quiet", quiet, "Print nothing on success (no progress line, no summary); warnings and errors still go to stderr");
  run->add_option("--threads", threads, "OpenMP threads for Gear and Verlet runs of 10000 discs or more (the pass over the discs, the pair forces, the neighbour-list builds); any count gives byte-identical output")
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

  CLI::App* verify = app.add_subcommand(
      "verify", "Read a run's file back and report damaged rows (checksums) and intact checkpoints");
  std::string verify_path;
  verify->add_option("file", verify_path, "A chute-sim output (HDF5)")->required();

  CLI::App* export_app = app.add_subcommand(
      "export", "Write a run's trajectory for viewers: the XDMF sidecar (ParaView) or a text trajectory (OVITO)");
  std::string export_path, export_format, export_output;
  bool export_xdmf = false, export_overwrite = false, export_quiet = false;
  double export_height = 0;
  export_app->add_option("file", export_path, "A chute-sim output (HDF5)")->required();
  export_app->add_flag("--xdmf", export_xdmf,
                       "Write the XDMF sidecar (RUN.xdmf and RUN.xdmf.hdf5 beside RUN.h5, or -o X.xdmf)");
  export_app->add_option("--format", export_format, "extxyz or lammps-dump: every frame as text (-o, default RUN.extxyz or RUN.lammpstrj)")
      ->check(CLI::IsMember({"xdmf", "extxyz", "lammps-dump"}));
  export_app->add_option("-o,--output", export_output, "The file to write");
  export_app->add_flag("--overwrite", export_overwrite, "Replace an existing text output");
  export_app->add_option("--height", export_height,
                         "Text formats: the cell's height in m (default: from the lowest bed disc to the highest disc top)")
      ->check(CLI::PositiveNumber);
  export_app->add_flag("-q,--quiet", export_quiet, "Print nothing on success");

  CLI::App* cg_app = app.add_subcommand(
      "cg", "Coarse-grain a stored run's frames: stress, mu, I, phi, coordination and fabric in height, to HDF5");
  chute::CgRunOptions cg_options;
  bool cg_quiet = false;
  cg_app->add_option("file", cg_options.input, "A chute-sim run with trajectory frames (HDF5)")->required();
  cg_app->add_option("-o,--output", cg_options.output, "The fields' file (default: RUN.cg.h5 beside RUN.h5)");
  cg_app->add_option("--set", cg_options.overrides,
                     "A coarse_grain.* or contacts.interval setting, e.g. --set coarse_grain.kernel=gaussian "
                     "(repeatable; the defaults otherwise, not the run's own sections; coarse_grain.interval "
                     "counts frames here)")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  cg_app->add_option("--from-time", cg_options.from_time, "Leave out the frames before this time, s")
      ->check(CLI::NonNegativeNumber);
  cg_app->add_flag("--overwrite", cg_options.overwrite, "Replace an existing output file");
  cg_app->add_flag("-q,--quiet", cg_quiet, "Print nothing on success");

  // CLI11 would answer a mistyped subcommand with "A subcommand is required": name it instead.
  if (argc > 1 && argv[1][0] != '-') {
    const std::string word = argv[1];
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) known = known || sub->check_name(word);
    if (!known) {
      std::fprintf(stderr, "chute-sim: unknown subcommand '%s' (the subcommands are: run, check, verify, export, cg); see chute-sim --help\n",
                   word.c_str());
      return chute::kExitUsage;
    }
  }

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
      if (output_option->count() > 0 && output.empty()) {
        std::fprintf(stderr, "chute-sim run: -o needs a file name (an empty one was given)\n");
        return chute::kExitUsage;
      }
      if (!resume.empty() && !overrides.empty()) {
        std::fprintf(stderr, "chute-sim run: --set cannot change a resumed run (its scene is stored in the file)\n");
        return chute::kExitUsage;
      }
      return run_command(scene_path, overrides, output, overwrite, quiet, threads, resume);
    }
    if (verify->parsed()) return verify_command(verify_path);
    if (cg_app->parsed()) {
      if (cg_app->count("-o") > 0 && cg_options.output.empty()) {
        std::fprintf(stderr, "chute-sim cg: -o needs a file name (an empty one was given)\n");
        return chute::kExitUsage;
      }
      return cg_command(cg_options, cg_quiet);
    }
    if (export_app->parsed())
      return export_command(export_path, export_xdmf, export_format, export_output, export_overwrite, export_quiet,
                            export_height);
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
    std::fprintf(stderr, "chute-sim: numerical failure at step %ld: %s\n", e.step(), e.what());
    return chute::kExitNumericalFailure;
  } catch (const chute::IoError& e) {
    std::fprintf(stderr, "chute-sim: I/O failure: %s\n", e.what());
    return chute::kExitIoFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chute-sim: internal error (please report it with the scene): %s\n", e.what());
    return chute::kExitInternal;
  }
}
