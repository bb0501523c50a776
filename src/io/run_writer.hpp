#pragma once
// The run's HDF5 file (H5MD layout: io/layout.hpp): created by a fresh run, reopened by a
// resumed one. No HDF5 type leaks out of src/io.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/discs.hpp"
#include "core/kinds.hpp"
#include "core/output.hpp"
#include "core/records.hpp"

namespace chute {

struct RunMetadata {
  std::string program_version;
  std::string scene_path;
  std::string scene_yaml_verbatim;
  std::string scene_yaml_resolved;
  std::vector<std::string> overrides;
  std::string integrator;   // e.g. "gear-3/16"
  std::string effect_set;   // e.g. "normal=hertz+damping, clamp=off, friction=haff-werner, rotation=on"
  std::string kernel;       // the instantiated kernel's name
  int threads = 1;  // pair-force threads (results do not depend on it)
  std::string observables = "none";  // observers beyond energies/trajectories, e.g. "profiles, clusters"
  double dt = 0;
  double chute_length = 0;  // fitted L, m
  double angle_deg = 0;
  double gravity = 0;
  std::string height_origin = "bed centre line y = 0";
  std::string created_utc;  // empty: now
};

// Fixed (time-independent) data written once at creation.
struct StaticData {
  std::vector<double> flow_radius, flow_mass, flow_inertia;
  std::vector<double> bed_x, bed_y, bed_radius;
  std::string bed_type;
};

// The same as views of arrays that outlive RunWriter::create: a run passes its engine's own
// arrays, which at 10^6 discs saves a 24 MB copy at the moment the file is created.
struct StaticDataView {
  std::span<const double> flow_radius, flow_mass, flow_inertia;
  std::span<const double> bed_x, bed_y, bed_radius;
  std::string bed_type;
  StaticDataView() = default;
  StaticDataView(const StaticData& d)  // implicit: create() takes either
      : flow_radius(d.flow_radius), flow_mass(d.flow_mass), flow_inertia(d.flow_inertia), bed_x(d.bed_x),
        bed_y(d.bed_y), bed_radius(d.bed_radius), bed_type(d.bed_type) {}
};

// What a guard found. /failure gets it with the last state that passed every guard before it,
// which the file already holds (RunWriter::write_last_good).
struct FailureRecord {
  long trip_step = 0;
  Guard guard = Guard::non_finite_state;
  std::vector<std::int64_t> particles; // flow disc indices involved
  double value = 0, limit = 0;         // the quantity that tripped and its limit
  std::string message;
};

// Everything a run needs to continue bit for bit from a flush (src/run/checkpoint.cpp decides
// what goes in): per-disc arrays of one length, named scalars, and the warnings said so far.
struct CheckpointRecord {
  long step = -1;
  std::vector<NamedArray> arrays;
  std::vector<std::pair<std::string, double>> scalars;
  std::vector<std::string> warnings;
  // The resolved scene the state belongs to: a resume refuses a file whose stored scene was
  // changed since (empty in files written before it was kept).
  std::string scene_resolved_yaml;
  // The run that wrote the slot as the slot records it (/parameters@run_id of its file, drawn
  // when the file was created; empty in files written before runs had an id). The writer
  // records its own file's; under the checksum, so a slot copied from another run's file is
  // told from this run's.
  std::string run_id;
  // The tangential springs of a law with history, (i, partner, stretch) triples of any count
  // (run/engine.hpp); a dataset of its own in the slot, absent for laws without history.
  bool has_contact_history = false;
  std::vector<double> contact_history;
  int slot = -1;  // which of the file's two slots it was read from
};

// Energies, trajectories, the run's status, failure and checkpoints, each in the layout of
// io/layout.hpp; the observables' groups as they declare them (OutputSink).
class RunWriter : public OutputSink {
 public:
  // Creates `path`. Throws IoError if it exists and !overwrite, or cannot be created.
  static std::unique_ptr<RunWriter> create(const std::string& path, bool overwrite,
                                           const RunMetadata& meta, const StaticDataView& fixed);
  // Opens an interrupted run's file to continue it: truncates the energy series to
  // `energy_rows` and the trajectory to `frame_rows` (the rows up to the checkpoint resumed
  // from), sets the status back to running. The next checkpoint goes to the slot other than
  // `kept_slot`, so the one resumed from survives until a newer one is complete.
  static std::unique_ptr<RunWriter> reopen(const std::string& path, std::size_t energy_rows,
                                           std::size_t frame_rows, int kept_slot);
  ~RunWriter() override = default;
  virtual void append_energy(const EnergySample& sample) = 0;
  virtual void append_frame(const FrameView& frame) = 0;
  // Records how the run ended (or, with RunStatus::running, that it goes on).
  virtual void write_run_status(RunStatus status, long last_step, const std::string& message) = 0;
  // Keeps `state` in the file (/last_good, overwritten in place) as the last state that passed
  // every guard, so the run holds no copy of it (44 B per disc). A writer without a file keeps
  // nothing.
  virtual void write_last_good(const FrameView&) {}
  // Writes /failure: the attributes, and the state of the last write_last_good (moved from
  // /last_good); flushes.
  virtual void write_failure(const FailureRecord& failure) = 0;
  // Writes `c` into the older of /checkpoint's two slots, with a checksum, then flushes. A
  // kill while it is written leaves the other slot intact.
  virtual void write_checkpoint(const CheckpointRecord& c) = 0;
  virtual void flush() = 0;  // throws IoError on failure
  virtual void close() = 0;  // idempotent
};

}  // namespace chute
