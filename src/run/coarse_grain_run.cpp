#include "run/coarse_grain_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "core/errors.hpp"
#include "core/kinds.hpp"
#include "io/file_identity.hpp"
#include "io/frame_export.hpp"
#include "io/run_writer.hpp"
#include "observe/coarse_grain_record.hpp"
#include "run/engine.hpp"
#include "run/run_driver.hpp"
#include "scene/scene_loader.hpp"

namespace chute {

namespace {

void check_overrides(const std::vector<std::string>& overrides) {
  for (const std::string& o : overrides)
    if (o.rfind("coarse_grain.", 0) != 0 && o.rfind("contacts.", 0) != 0)
      throw UsageError("cg: --set " + o + ": only coarse_grain.* and contacts.interval can be set here (the run "
                       "itself is what its file holds)");
}

void copy_frame(const TrajectoryFrame& frame, Discs& d) {
  d.x = frame.x, d.y = frame.y, d.vx = frame.vx, d.vy = frame.vy, d.omega = frame.omega;
}

}  // namespace

CgRunSummary coarse_grain_run(const CgRunOptions& o) {
  check_overrides(o.overrides);
  refuse_unsafe_output(o.output, {{o.input, "the run it reads"}});
  TrajectoryReader reader(o.input);
  const TrajectoryInfo& info = reader.info();
  if (reader.scene_resolved_yaml().empty())
    throw NotARunError(o.input + ": holds no resolved scene (/parameters/scene_resolved_yaml)");
  // The coarse-graining is chosen afresh: the defaults and the user's settings, not the live
  // section the run may have had. Every stored frame is a sample (coarse_grain.interval counts
  // frames here, not steps) unless the user's settings, applied after, say otherwise.
  std::vector<std::string> overrides = {"coarse_grain.interval=1"};
  overrides.insert(overrides.end(), o.overrides.begin(), o.overrides.end());
  const std::string scene = without_sections(reader.scene_resolved_yaml(), {"coarse_grain", "contacts"});
  const LoadedScene loaded = load_scene_text(scene, o.input + " (its stored scene)", overrides);
  const Scene& s = loaded.scene;
  std::size_t first = 0;
  while (first < info.frames && info.times[first] < o.from_time) ++first;
  if (first == info.frames)
    throw UsageError("cg: " + o.input + " has no complete trajectory frame at or after t = " +
                     std::to_string(o.from_time) + " s (" + std::to_string(info.frames) + " frames)");

  // An engine that never steps: it holds the run's contact law and bed and resolves contacts.
  Discs discs;
  discs.resize(info.discs);
  discs.radius = reader.radius(), discs.mass = reader.mass(), discs.inertia = reader.inertia();
  TrajectoryFrame frame;
  reader.read_frame(first, frame);
  copy_frame(frame, discs);
  Chute chute{info.chute_length, BedDiscs{reader.bed_x(), reader.bed_y(), reader.bed_radius()}};
  Engine engine(s, std::move(chute), discs);
  if (engine.has_contact_history())
    throw UsageError("cg: " + o.input + " ran with effects.friction: " + to_string(s.effects.friction) +
                     ", whose tangential springs are not stored with the frames, so a stored frame's contact forces "
                     "are not known; coarse-grain such a run live (coarse_grain.interval > 0 in its scene)");

  RunMetadata meta = metadata_of(loaded, engine);
  meta.scene_path = o.input;
  meta.observables = std::string(s.contacts.interval > 0 ? "coarse-grain, contacts" : "coarse-grain") +
                     " (from the stored frames of " + o.input + ")";
  std::unique_ptr<RunWriter> writer = RunWriter::create(o.output, o.overwrite, meta, static_data(engine, s));

  CgRunSummary summary;
  const CgGrid grid = cg_grid(s.coarse_grain, s.particles.radius, s.chute.angle_deg, info.chute_length, discs);
  summary.bins = static_cast<std::size_t>(grid.bins);
  summary.kernel = to_string(grid.kernel);
  const long every = std::max(1L, s.coarse_grain.interval);
  CgRecorder fields(grid, every * std::max(1L, s.output.trajectory_interval), s.coarse_grain.average,
                    s.coarse_grain.steady_tolerance);
  std::unique_ptr<ContactRecorder> contact_output;
  long last_step = info.steps[first];
  try {
    fields.begin(*writer, {{"source_run", o.input},
                           {"first_frame_time_s", info.times[first]},
                           {"frames_per_sample", std::int64_t{every}}});
    if (s.contacts.interval > 0) {
      contact_output = std::make_unique<ContactRecorder>(s.contacts.interval);
      contact_output->begin(*writer);
    }
    // The groups' own metadata on disk before any record: a disk that fills later stops a record,
    // not the file's index.
    writer->flush();
    ContactList contacts;
    long flushed_records = 0;
    for (std::size_t k = first; k < info.frames; ++k) {
      if (o.stop_requested && o.stop_requested->load()) {
        summary.interrupted = true;
        break;
      }
      const bool sampled = (k - first) % static_cast<std::size_t>(every) == 0;
      const bool listed = contact_output && info.steps[k] % s.contacts.interval == 0;
      if (!sampled && !listed) continue;
      if (k != first) reader.read_frame(k, frame), copy_frame(frame, discs);
      const auto t0 = std::chrono::steady_clock::now();
      engine.contacts_of(discs, contacts);
      const auto t1 = std::chrono::steady_clock::now();
      if (sampled) fields.add(discs, contacts, info.steps[k], info.times[k], *writer), ++summary.frames;
      summary.contact_seconds += std::chrono::duration<double>(t1 - t0).count();
      summary.field_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      if (listed) contact_output->add(contacts, info.steps[k], info.times[k], *writer);
      last_step = info.steps[k];
      // Flushed with every record: a kill or a full disk keeps every record before it.
      if (fields.records() != flushed_records) writer->flush(), flushed_records = fields.records();
      if (o.progress) o.progress(k + 1 - first, info.frames - first);
    }
    summary.records = fields.records();
    const std::string message = std::string(summary.interrupted ? "stopped by a signal after " : "coarse-grained ") +
                                std::to_string(summary.frames) + " frames of " + o.input + " into " +
                                std::to_string(summary.records) + " records";
    writer->write_run_status(summary.interrupted ? RunStatus::interrupted : RunStatus::completed, last_step, message);
    writer->close();
  } catch (const IoError& e) {
    try {  // best effort: a full disk may still take the few bytes of the status
      writer->write_run_status(RunStatus::io_failure, last_step, e.what());
      writer->close();
    } catch (const IoError&) {
    }
    throw;
  }
  return summary;
}

}  // namespace chute
