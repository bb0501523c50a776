#include "run/run_driver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/errors.hpp"
#include "core/kinds.hpp"
#include "core/steps.hpp"
#include "core/utc_time.hpp"
#include "io/run_reader.hpp"
#include "io/file_identity.hpp"
#include "io/layout.hpp"
#include "io/run_writer.hpp"
#include "io/xdmf_writer.hpp"
#include "observe/observers.hpp"
#include "run/checkpoint.hpp"
#include "scene/scene_loader.hpp"
#include "setup/bed.hpp"
#include "version.hpp"

namespace chute {

StaticDataView static_data(const Engine& engine, const Scene& s) {
  StaticDataView f;
  const Discs& d = engine.discs();
  f.flow_radius = d.radius;
  f.flow_mass = d.mass;
  f.flow_inertia = d.inertia;
  f.bed_x = engine.chute().bed.x;
  f.bed_y = engine.chute().bed.y;
  f.bed_radius = engine.chute().bed.radius;
  f.bed_type = to_string(s.bed.type);
  return f;
}

FrameView frame_of(const Engine& engine) {
  const Discs& d = engine.discs();
  FrameView v;
  v.step = engine.step();
  v.time = engine.time();
  v.n = d.size();
  v.x = d.x.data();
  v.y = d.y.data();
  v.image = d.image.data();
  v.vx = d.vx.data();
  v.vy = d.vy.data();
  v.omega = d.omega.data();
  return v;
}

RunMetadata metadata_of(const LoadedScene& loaded, const Engine& engine) {
  const Scene& s = loaded.scene;
  RunMetadata meta;
  meta.program_version = kProgramVersion;
  meta.scene_path = loaded.source_path;
  meta.scene_yaml_verbatim = loaded.verbatim_yaml;
  meta.scene_yaml_resolved = loaded.resolved_yaml;
  meta.overrides = loaded.overrides;
  meta.integrator = to_string(s.integration.integrator);
  meta.effect_set = engine.effect_set();
  meta.kernel = engine.kernel_name();
  meta.dt = s.integration.dt;
  meta.chute_length = engine.chute().length;
  meta.angle_deg = s.chute.angle_deg;
  meta.gravity = s.effects.gravity ? s.chute.gravity : 0.0;
  meta.created_utc = utc_now();
  return meta;
}

namespace {

// What to change after a guard trips: only the remedies this scene can use (the clamp and
// the split method act on the damping, which an elastic scene does not have).
std::string guard_advice(const Scene& s) {
  std::string advice = "try a smaller integration.dt";
  if (s.effects.normal_damping) {
    char rate[64];
    std::snprintf(rate, sizeof rate, " (gamma_N dt = %.3g", s.contact.gamma_N * s.integration.dt);
    advice += std::string(rate) + "; limits per integrator: docs/reports/accuracy.md)";
    if (!s.effects.clamp_normal_force) advice += ", effects.clamp_normal_force: true";
    if (s.integration.integrator != IntegratorKind::verlet_exact_damping) advice += ", or integrator verlet-exact-damping";
  } else {
    advice += " (the contacts are elastic: the step must resolve the Hertz collision time that chute-sim check "
              "prints)";
  }
  return advice;
}

std::string describe_trip(const GuardTrip& t, const Scene& s) {
  std::string who;
  for (auto p : t.particles) who += (who.empty() ? " disc " : " and disc ") + std::to_string(p);
  char buf[256];
  switch (t.guard) {
    case Guard::overlap:
      std::snprintf(buf, sizeof buf, "overlap of%s reached %.3g of the smaller radius (guards.max_overlap = %g)",
                    who.c_str(), t.value, t.limit);
      break;
    case Guard::step_length:
      std::snprintf(buf, sizeof buf, "%s moved %.3g radii in one step (guards.max_step_fraction = %g)",
                    who.c_str() + 1, t.value, t.limit);
      break;
    case Guard::energy_balance:
      std::snprintf(buf, sizeof buf,
                    "the energy balance is off by %.3g of the energy in play (guards.max_energy_residual = %g): "
                    "the integration creates energy",
                    t.value, t.limit);
      break;
    case Guard::below_bed:
      std::snprintf(buf, sizeof buf, "%s went below the bed's centre line (y = %.3g m): it tunnelled through",
                    who.c_str() + 1, t.value);
      break;
    case Guard::non_finite_state:
      std::snprintf(buf, sizeof buf, "the state became non-finite (numerical blow-up)");
      break;
  }
  return "guard '" + std::string(name_of(t.guard)) + "' at step " + std::to_string(t.step) + ": " + buf + "; " +
         guard_advice(s);
}

// the file. Returns how the run ended (completed, steady_state or interrupted); throws NumericalFailure after recording a
// stopping guard in the file.
RunStatus advance_to_end(Engine& engine, RunWriter& writer, const Scene& s, const RunOptions& options,
                           Observers& observers, LoopState& loop, bool fresh) {
  const long total = s.integration.steps;
  const long energy_every = s.output.energy_interval;
  const long frame_every = s.output.trajectory_interval;
  const long flush_every = s.output.flush_interval;
  constexpr long kCheckChunk = 200;  // steps between snapshots, clock and stop-flag checks
  // A tripped guard either stops the run (writing /failure) or, with guards.on_trip: warn, is
  // said once and turned off for the rest of the run.
  auto handle = [&](const GuardTrip& trip) {
    const std::string msg = describe_trip(trip, s);
    if (s.guards.on_trip == GuardAction::stop || trip.guard == Guard::non_finite_state) {
      writer.write_failure({trip.step, trip.guard, trip.particles, trip.value, trip.limit, msg});
      observers.finish(writer, s.integration.dt);
      writer.write_run_status(RunStatus::numerical_failure, loop.last_good_step, msg);
      writer.close();
      throw NumericalFailure(trip.step, msg);
    }
    loop.warnings.push_back(msg);
    if (options.warn) options.warn(msg);
    GuardLimits& limits = engine.guard_limits();
    switch (trip.guard) {
      case Guard::overlap: limits.max_overlap = INFINITY; break;
      case Guard::step_length: limits.max_step_fraction = INFINITY; break;
      case Guard::below_bed: limits.bed_below = false; break;
      case Guard::energy_balance: loop.energy_limit = INFINITY; break;
      case Guard::non_finite_state: break;  // always stops (above)
    }
    engine.clear_trip();
  };
  bool steady_stop = false;
  // Resolved once per step, and only when an observer due at it asks.
  ContactList contacts;
  long contacts_step = -1;
  const ContactSource contacts_now = [&]() -> std::span<const Contact> {
    if (contacts_step != engine.step()) engine.contacts(contacts), contacts_step = engine.step();
    return contacts;
  };
  auto record = [&] {
    const long step = engine.step();
    if (energy_every > 0 && step % energy_every == 0) {
      const EnergySample e = engine.energy();
      writer.append_energy(e);
      steady_stop = observers.on_energy(e) || steady_stop;
      // docs/model.md's balance: an unstable step creates energy. Against the energy in play, so a
      // run without dissipation (an elastic box) is judged by its kinetic energy instead. The
      // dissipated energies count by size: a reading whose friction does work (eq. 6 as printed)
      // books it as negative dissipation, which must not cancel the energy it made.
      if (std::isnan(loop.initial_total)) loop.initial_total = e.total();
      const double in_play = std::abs(e.dissipated_normal) + std::abs(e.dissipated_tangential) +
                             e.kinetic_translational + e.kinetic_rotational + e.elastic;
      const double residual = std::abs(e.total() - loop.initial_total);
      if (residual > loop.energy_limit * in_play && in_play > 0)
        handle({step, Guard::energy_balance, {}, residual / in_play, loop.energy_limit});
    }
    if (frame_every > 0 && step % frame_every == 0) writer.append_frame(frame_of(engine));
    observers.observe(engine.discs(), step, engine.time(), writer, contacts_now);
  };
  auto stop_requested = [&] {
    return (options.stop_requested && options.stop_requested->load()) ||
           (options.stop_at_step >= 0 && engine.step() >= options.stop_at_step);
  };
  // The state the engine holds now passed every guard: the file keeps it for /failure.
  auto keep_as_last_good = [&] {
    writer.write_last_good(frame_of(engine));
    loop.last_good_step = engine.step();
  };
  if (fresh) record();
  keep_as_last_good();  // step 0, or the checkpoint resumed from (so both runs agree from here)
  if (fresh) writer.write_checkpoint(checkpoint_of(engine, loop));
  auto last_progress = std::chrono::steady_clock::now();
  loop.timer_start = last_progress;  // the step rate counts the loop, not the start-up
  const long first_step = engine.step();
  while (engine.step() < total) {
    const long now = engine.step();
    const long next = std::min({total, next_multiple(now, energy_every), next_multiple(now, frame_every),
                                next_multiple(now, flush_every), observers.next_due(now), now + kCheckChunk});
    engine.advance(next - now);
    if (const GuardTrip trip = engine.trip(); trip.tripped()) {
      handle(trip);
      continue;  // warned: the chunk stopped early, resume it
    }
    record();
    const bool stopping = stop_requested() && engine.step() < total;
    // A finished run needs no checkpoint (nothing is left to resume); at 10^6 discs one costs as
    // much as a few hundred steps.
    const bool checkpoint = (engine.step() % flush_every == 0 && engine.step() < total) || stopping;
    // A checkpoint's state is the last good one too (a run resumed from it starts so); between
    // checkpoints it is renewed so that it is < 2 chunks old. After the last step none is needed.
    if (checkpoint || (engine.step() < total && engine.step() - loop.last_good_step >= kCheckChunk))
      keep_as_last_good();
    if (checkpoint)
      writer.write_checkpoint(checkpoint_of(engine, loop));
    else if (engine.step() % flush_every == 0)
      writer.flush();
    const auto wall = std::chrono::steady_clock::now();
    if (options.progress && wall - last_progress > std::chrono::milliseconds(500)) {
      options.progress({first_step, engine.step(), total,
                        std::chrono::duration<double>(wall - loop.timer_start).count()});
      last_progress = wall;
    }
    if (stopping) return RunStatus::interrupted;
    if (steady_stop) return RunStatus::steady_state;
  }
  return RunStatus::completed;
}

// Runs the loop and records how it ended (shared by a fresh run and a resumed one).
RunSummary finish_run(Engine& engine, RunWriter& writer, const Scene& s, const RunOptions& options, LoopState& loop,
                      Observers& observers, bool fresh, const std::string& note) {
  const auto t0 = std::chrono::steady_clock::now();
  RunSummary summary;
  summary.kernel = engine.kernel_name();
  summary.first_step = engine.step();
  summary.total_steps = s.integration.steps;
  summary.particles = engine.discs().size();
  try {
    if (fresh) observers.begin(writer);
    summary.status = advance_to_end(engine, writer, s, options, observers, loop, fresh);
    std::string message = summary.status == RunStatus::completed ? "ran all " + std::to_string(s.integration.steps) + " steps"
                          : summary.status == RunStatus::steady_state
                              ? "stopped at the steady state (regime.stop_at_steady) after step " +
                                    std::to_string(engine.step())
                              : "stopped by a signal after step " + std::to_string(engine.step());
    observers.finish(writer, s.integration.dt);
    message += note;
    for (const std::string& w : loop.warnings) message += "; warning: " + w;
    writer.write_run_status(summary.status, engine.step(), message);
    writer.close();
  } catch (const IoError& e) {
    try {  // best effort: a full disk may still take the few bytes of the status
      writer.write_run_status(RunStatus::io_failure, engine.step(), e.what());
      writer.close();
    } catch (const IoError&) {
    }
    throw;
  }
  summary.steps_done = engine.step();
  summary.max_overlap_ratio = engine.max_overlap_ratio();
  summary.neighbour_builds = engine.neighbour_builds();
  summary.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - std::max(t0, loop.timer_start)).count();
  return summary;
}

// The run's own time series with the rows a checkpoint needs of each.
std::vector<std::pair<std::string, std::size_t>> series_up_to(long energy_rows, long frame_rows) {
  std::vector<std::pair<std::string, std::size_t>> series;
  const auto frames = static_cast<std::size_t>(frame_rows), samples = static_cast<std::size_t>(energy_rows);
  for (const char* name : {"position/step", "position/time", "position/value", "image/value", "velocity/value",
                           "angular_velocity/value"})
    series.emplace_back(std::string("/particles/flow/") + name, frames);
  series.emplace_back(layout::kEnergyStepPath, samples);
  series.emplace_back("/observables/energy/kinetic_translational/time", samples);
  for (const layout::EnergySpec& e : layout::kEnergies)
    series.emplace_back(std::string("/observables/energy/") + e.name + "/value", samples);
  return series;
}

// Rows of a series sampled every `interval` steps from step 0 in a run of `steps` steps.
long rows_written_by(long steps, long interval) { return interval > 0 ? steps / interval + 1 : 0; }

// Rows of a series sampled every `interval` steps from step 0 that a checkpoint at `step`
// needs, or -1 when the file does not hold them all (a kill between the rows and the flush).
long rows_needed(const std::vector<long>& steps, long interval, long step) {
  const long rows = rows_written_by(step, interval);
  if (rows == 0) return 0;
  if (static_cast<long>(steps.size()) < rows || steps[static_cast<std::size_t>(rows - 1)] != (rows - 1) * interval)
    return -1;
  return rows;
}

}  // namespace

namespace {

// The keys whose lines differ between two resolved scenes, "section.key: old -> new" (the
// resolved YAML has one key per line, in a fixed order, under its section).
std::string scene_differences(const std::string& was, const std::string& now) {
  auto lines = [](const std::string& text) {
    std::vector<std::string> out;
    std::size_t from = 0;
    while (from <= text.size()) {
      const std::size_t to = std::min(text.find('\n', from), text.size());
      out.push_back(text.substr(from, to - from));
      from = to + 1;
    }
    return out;
  };
  const std::vector<std::string> a = lines(was), b = lines(now);
  std::string section, out;
  for (std::size_t k = 0; k < std::max(a.size(), b.size()); ++k) {
    const std::string& x = k < a.size() ? a[k] : std::string();
    const std::string& y = k < b.size() ? b[k] : std::string();
    if (!x.empty() && x[0] != ' ') section = x.substr(0, x.find(':'));
    if (x == y) continue;
    auto trimmed = [](const std::string& line) { return line.substr(std::min(line.find_first_not_of(' '), line.size())); };
    if (!out.empty()) out += "; ";
    out += (x.empty() || x[0] != ' ' ? "" : section + ".") + trimmed(x) + " -> " + trimmed(y);
    if (out.size() > 400) return out + "; ...";
  }
  return out.empty() ? "they differ" : out;
}

}  // namespace

namespace {

// What a run reads, which its output (and its sidecar) must never replace.
std::vector<InputFile> inputs_of(const LoadedScene& loaded) {
  std::vector<InputFile> inputs{{loaded.source_path, "the scene file itself"}};
  if (loaded.scene.initial.kind == InitialKind::file) inputs.push_back({loaded.scene.initial.file, "the scene's initial.file"});
  return inputs;
}

}  // namespace

namespace {

// The XDMF sidecar beside the closed file (io/xdmf_writer.hpp), for a run that ended, stopped at
// a signal or at a guard; none for a run without trajectories (an older one of chute-sim's is
// removed). The HDF5 file is the product: a sidecar that cannot be written is a warning, and the
// run's exit code stays as it is.
template <typename Finish>
RunSummary with_xdmf_sidecar(const std::string& path, const Scene& s, const std::vector<InputFile>& inputs,
                              const RunOptions& options, Finish finish) {
  auto write_sidecar = [&] {
    try {
      XdmfOptions sidecar;
      sidecar.inputs = inputs;
      if (s.output.trajectory_interval > 0) write_xdmf_sidecar(path, sidecar);
      else remove_xdmf_sidecar(path);
    } catch (const std::exception& e) {
      remove_xdmf_sidecar(path);  // an older one would describe another run
      const std::string msg = std::string("no XDMF sidecar for ") + path + " (the run's file is complete; `chute-sim export " +
                              path + " --xdmf` writes it): " + e.what();
      if (options.warn) options.warn(msg);
      else std::fprintf(stderr, "chute-sim: warning: %s\n", msg.c_str());
    }
  };
  try {
    RunSummary summary = finish();
    write_sidecar();
    return summary;
  } catch (const NumericalFailure&) {
    write_sidecar();
    throw;
  }
}

}  // namespace

RunSummary run_scene(const LoadedScene& loaded, const RunOptions& options) {
  const std::vector<InputFile> inputs = inputs_of(loaded);
  refuse_unsafe_output(options.output_path, inputs);
  Engine engine = make_engine(loaded.scene);  // scene errors surface before the output file exists
  engine.set_threads(options.threads);
  Observers observers(loaded.scene, engine.chute().length, engine.discs());
  RunMetadata meta = metadata_of(loaded, engine);
  meta.observables = observers.describe();
  meta.threads = engine.threads();
  auto writer = RunWriter::create(options.output_path, options.overwrite, meta, static_data(engine, loaded.scene));
  LoopState loop = fresh_loop_state(engine, loaded.scene);
  loop.scene_resolved_yaml = loaded.resolved_yaml;
  RunSummary summary = with_xdmf_sidecar(options.output_path, loaded.scene, inputs, options, [&] {
    return finish_run(engine, *writer, loaded.scene, options, loop, observers, true, "");
  });
  summary.output_path = options.output_path;
  return summary;
}

RunSummary resume_run(const std::string& path, const RunOptions& options) {
  StoredRun stored = read_stored_run(path);
  const std::optional<RunStatus> stored_status = run_status_named(stored.status);
  if (stored_status == RunStatus::completed || stored_status == RunStatus::steady_state)
    throw UsageError(path + ": the run already completed (" + stored.message + "); nothing to resume");
  if (stored_status == RunStatus::numerical_failure)
    throw UsageError(path + ": the run stopped with a numerical failure, which a resume would repeat: " +
                     stored.message);
  const std::string no_checkpoint = path + ": no complete checkpoint to resume from (the run stopped before its "
                                           "first flush, or the file predates checkpoints); run the scene again";
  for (const SlotTrouble& t : stored.slot_troubles)
    if (t.kind == SlotTrouble::Kind::foreign)
      throw IoError(path + ": " + t.why + "; a resume would continue another run's state in this file, so it is "
                    "refused: run the scene again");
  // A slot stopped while being rewritten is the first flush that did not finish; a checksum that
  // fails is damage, named with the other slot's state.
  const bool damaged = std::any_of(stored.slot_troubles.begin(), stored.slot_troubles.end(),
                                   [](const SlotTrouble& t) { return t.kind == SlotTrouble::Kind::damaged; });
  if (stored.checkpoints.empty() && damaged) {
    std::string troubles;
    for (const SlotTrouble& t : stored.slot_troubles) troubles += (troubles.empty() ? "" : "; ") + t.why;
    throw IoError(path + ": no sound checkpoint to resume from: " + troubles +
                  "; `chute-sim verify " + path + "` checks the rest of the file; run the scene again");
  }
  if (stored.checkpoints.empty()) throw UsageError(no_checkpoint);
  // The scene a checkpoint's state belongs to must be the one the file now stores: an edit of
  // the stored scene would resume with other physics than the state was made with.
  for (const CheckpointRecord& c : stored.checkpoints)
    if (!c.scene_resolved_yaml.empty() && c.scene_resolved_yaml != stored.scene_yaml_resolved)
      throw IoError(path + ": /parameters/scene_resolved_yaml differs from the scene the checkpoint at step " +
                    std::to_string(c.step) + " was written with (" +
                    scene_differences(c.scene_resolved_yaml, stored.scene_yaml_resolved) +
                    "); a resume would mix physics, so it is refused: run the scene again");
  const LoadedScene loaded = load_scene_text(stored.scene_yaml_resolved, path + ": /parameters/scene_resolved_yaml");
  const Scene& s = loaded.scene;
  Observers observers(s, 1.0, Discs{});
  if (observers.describe() != "none")
    throw UsageError(path + ": the scene has observers (" + observers.describe() +
                     ") whose state a checkpoint does not carry yet; a resumed run would restart them, so run the "
                     "scene again instead");
  // The bed is not stored as state: it is rebuilt from the scene (the rough one from its seed)
  // and must come out bit for bit as the file has it.
  Chute chute = build_chute(s);
  if (chute.length != stored.chute_length || chute.bed.x != stored.bed_x || chute.bed.y != stored.bed_y ||
      chute.bed.radius != stored.bed_radius)
    throw IoError(path + ": the bed rebuilt from the stored scene differs from the file's (written by another "
                         "version of chute-sim?); the run cannot continue bit for bit");
  // No series can hold more rows than the scene writes. One that claims more was resized after
  // the run: truncating its unwritten rows to the checkpoint's would take HDF5 minutes (it
  // visits every chunk position it removes), and the file is not the run's as it wrote it.
  const std::vector<SeriesExtent> overlong =
      series_longer_than(path, series_up_to(rows_written_by(s.integration.steps, s.output.energy_interval),
                                            rows_written_by(s.integration.steps, s.output.trajectory_interval)));
  if (!overlong.empty()) {
    const SeriesExtent& e = overlong.front();
    throw IoError(path + ": " + e.dataset + " claims " + std::to_string(e.claimed) + " rows (its written chunks hold " +
                  std::to_string(e.written) + "), more than the " + std::to_string(e.limit) +
                  " its scene writes: the file was altered after the run, so it is not resumed; run the scene again");
  }
  // The newest checkpoint whose rows the file holds, each read back: a chunk that fails its
  // checksum or never reached the disk (a flush that failed) rules out every checkpoint that
  // needs it, so a resume never builds on rows that are not there.
  CheckpointRecord* from = nullptr;
  long energy_rows = 0, frame_rows = 0;
  std::string damage;
  for (CheckpointRecord& c : stored.checkpoints) {
    energy_rows = rows_needed(stored.energy_steps, s.output.energy_interval, c.step);
    frame_rows = rows_needed(stored.frame_steps, s.output.trajectory_interval, c.step);
    if (energy_rows < 0 || frame_rows < 0 || c.step > s.integration.steps) continue;
    const std::vector<DamagedRows> damaged = damaged_rows(path, series_up_to(energy_rows, frame_rows));
    if (damaged.empty()) {
      from = &c;
      break;
    }
    damage = describe_damage(damaged);
  }
  if (from == nullptr && !damage.empty())
    throw IoError(path + ": damaged before every checkpoint (" + damage +
                  "); `chute-sim verify " + path + "` lists every damaged row; run the scene again");
  if (from == nullptr) throw UsageError(no_checkpoint);
  Discs material;
  material.radius = std::move(stored.flow_radius), material.mass = std::move(stored.flow_mass);
  material.inertia = std::move(stored.flow_inertia);
  // The newest slot's arrays, when the resume falls back to the older one, would only hold
  // memory for the whole run (190 MB at 10^6 Gear discs).
  for (CheckpointRecord& c : stored.checkpoints)
    if (&c != from) c.arrays = {};
  const int slot = from->slot;
  const long from_step = from->step;
  auto [engine_state, loop] = states_of(from->arrays.empty() ? read_checkpoint(path, *from) : std::move(*from),
                                        std::move(material), path);
  // Built at the checkpoint's positions, so the first force evaluation (and the split method's
  // contact list) is the one the interrupted run had; then every carried value is moved in.
  Engine engine(s, std::move(chute), engine_state.discs);
  engine.restore(std::move(engine_state));
  engine.set_threads(options.threads);
  auto writer = RunWriter::reopen(path, static_cast<std::size_t>(energy_rows), static_cast<std::size_t>(frame_rows),
                                  slot);
  RunSummary summary = with_xdmf_sidecar(path, s, {}, options, [&] {
    return finish_run(engine, *writer, s, options, loop, observers, false,
                      "; resumed from the checkpoint at step " + std::to_string(from_step));
  });
  summary.output_path = path;
  return summary;
}

}  // namespace chute
