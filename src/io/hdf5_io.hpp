#pragma once
// The run's HDF5 file (H5MD layout) and reading discs from HDF5. No HDF5 type leaks out of
// hdf5_io.cpp: it is the only translation unit that includes hdf5.h.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/discs.hpp"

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
  std::string created_utc;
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

struct EnergySample {
  long step = 0;
  double time = 0;
  double kinetic_translational = 0;
  double kinetic_rotational = 0;
  double elastic = 0;
  double potential_gravity = 0;  // -sum M g.x on unwrapped positions
  double dissipated_normal = 0;  // cumulative
  double dissipated_tangential = 0;
  double total() const {
    return kinetic_translational + kinetic_rotational + elastic + potential_gravity +
           dissipated_normal + dissipated_tangential;
  }
};

// One trajectory frame; pointers are valid for the duration of the append call. n entries each.
struct FrameView {
  long step = 0;
  double time = 0;
  std::size_t n = 0;
  const double* x = nullptr;   // wrapped into [0, L)
  const double* y = nullptr;
  const std::int32_t* image = nullptr;  // periodic image count in x: unwrapped = x + image * L
  const double* vx = nullptr;
  const double* vy = nullptr;
  const double* omega = nullptr;
};

// What a guard found. /failure gets it with the last state that passed every guard before it,
// which the file already holds (RunWriter::write_last_good).
struct FailureRecord {
  long trip_step = 0;
  std::string guard;                   // which guard tripped
  std::vector<std::int64_t> particles; // flow disc indices involved
  double value = 0, limit = 0;         // the quantity that tripped and its limit
  std::string message;
};

// Height profiles: written once as a header, then one record per averaging window.
struct ProfileHeader {
  std::vector<double> bin_edges;  // m, heights above the bed's centre line
  long interval = 0;              // steps between sampled frames
  long average = 1;               // sampled frames per record
  bool has_cluster_density = false;
};
struct ProfileRecord {
  long step = 0;                  // last sampled step of the window
  double time = 0;                // s, midpoint of the window
  double window_start = 0, window_end = 0;  // s, first and last sampled frame
  long samples = 0;
  long above_top = 0;             // centres above the last bin, summed over the samples
  std::vector<double> area_fraction, number_density, mean_count, velocity_x, velocity_y, temperature,
      cluster_density;
};

struct ClusterHeader {
  double lambda = 0;
  long min_steps = 0, check_interval = 0, interval = 0;
};
struct ClusterFrame {
  long step = 0;
  double time = 0;
  const std::int32_t* cluster_id = nullptr;  // n entries: cluster index or -1
  std::vector<std::int64_t> sizes;           // sizes of clusters 0, 1, ...
};

// Kink and steady-state markers (regime.hpp), written at the end of a run.
struct RegimeRecord {
  bool kink_searched = false, kink_detected = false;
  long kink_step = -1;
  double kink_time = 0, slope_before = 0, slope_after = 0, sharpness = 0;
  double kink_after_time = 0, kink_min_slope_ratio = 0, kink_min_sharpness = 0;
  bool steady_searched = false, steady_reached = false;
  long steady_step = -1;
  double steady_time = 0, steady_tolerance = 0, steady_window = 0, last_change = 0;
};

// Everything a run needs to continue bit for bit from a flush (engine.cpp decides what goes
// in): per-disc arrays of one length, named scalars, and the warnings said so far.
struct CheckpointRecord {
  long step = -1;
  std::vector<NamedArray> arrays;
  std::vector<std::pair<std::string, double>> scalars;
  std::vector<std::string> warnings;
  int slot = -1;  // which of the file's two slots it was read from
};

class RunWriter {
 public:
  // Creates `path`. Throws IoError if it exists and !overwrite, or cannot be created.
  static std::unique_ptr<RunWriter> create(const std::string& path, bool overwrite,
                                           const RunMetadata& meta, const StaticDataView& fixed);
  // Opens an interrupted run's file to continue it: truncates the energy series to
  // `energy_rows` and the trajectory to `frame_rows` (the rows up to the checkpoint resumed
  // from), sets the status back to "running". The next checkpoint goes to the slot other
  // than `kept_slot`, so the one resumed from survives until a newer one is complete.
  static std::unique_ptr<RunWriter> reopen(const std::string& path, std::size_t energy_rows,
                                           std::size_t frame_rows, int kept_slot);
  virtual ~RunWriter() = default;
  virtual void append_energy(const EnergySample& sample) = 0;
  virtual void append_frame(const FrameView& frame) = 0;
  // Records how the run ended: status "completed" | "numerical_failure" | "interrupted" | "io_failure".
  virtual void write_run_status(const std::string& status, long last_step, const std::string& message) = 0;
  // Keeps `state` in the file (/last_good, overwritten in place) as the last state that passed
  // every guard, so the run holds no copy of it (44 B per disc). A writer without a file keeps
  // nothing.
  virtual void write_last_good(const FrameView&) {}
  // Writes /failure: the attributes, and the state of the last write_last_good (moved from
  // /last_good); flushes.
  virtual void write_failure(const FailureRecord& failure) = 0;
  virtual void begin_profiles(const ProfileHeader& header) = 0;  // once, before append_profile
  virtual void append_profile(const ProfileRecord& record) = 0;
  virtual void begin_clusters(const ClusterHeader& header) = 0;  // once, before append_clusters
  virtual void append_clusters(const ClusterFrame& frame) = 0;
  virtual void write_regime(const RegimeRecord& record) = 0;
  // Writes `c` into the older of /checkpoint's two slots, with a checksum, then flushes. A
  // kill while it is written leaves the other slot intact.
  virtual void write_checkpoint(const CheckpointRecord& c) = 0;
  virtual void flush() = 0;  // throws IoError on failure
  virtual void close() = 0;  // idempotent
};

// Discs read from an HDF5 file: either a chute-sim output (last trajectory frame of
// /particles/flow) or top-level datasets position (N,2), velocity (N,2), angular_velocity (N),
// radius (N), mass (N).
struct DiscTable {
  std::vector<double> x, y, vx, vy, omega, radius, mass;
};
DiscTable read_discs_hdf5(const std::string& path);

// What `run --resume` needs from a run's file. Throws IoError when it cannot be read.
struct StoredRun {
  std::string status, message;  // /parameters/run_status
  long last_step = 0;
  std::string scene_path, scene_yaml_resolved;
  double chute_length = 0;
  std::vector<double> flow_radius, flow_mass, flow_inertia, bed_x, bed_y, bed_radius;
  std::vector<long> energy_steps, frame_steps;  // as stored (may run past the checkpoints)
  // Slots whose checksum holds, newest first; only the newest holds its arrays.
  std::vector<CheckpointRecord> checkpoints;
};
StoredRun read_stored_run(const std::string& path);
// A checkpoint of read_stored_run's without its arrays, read again with them (checksum checked).
CheckpointRecord read_checkpoint(const std::string& path, const CheckpointRecord& header);

// A whole numeric dataset of any file, converted to double (tests compare runs bit for bit).
std::vector<double> read_dataset_doubles(const std::string& path, const std::string& dataset);

}  // namespace chute
