#pragma once
// Reading a run's file back: what `run --resume` needs, and any numeric dataset (tests).

#include <string>
#include <vector>

#include "io/run_writer.hpp"

namespace chute {

// A finished checkpoint slot that is not among a file's checkpoints, and why.
struct SlotTrouble {
  enum class Kind {
    rewriting,  // its step reads -1: the run stopped while it rewrote the slot
    damaged,    // its checksum fails
    foreign,    // sound, but written by another run (its run id is not the file's)
  };
  int slot = -1;
  Kind kind = Kind::damaged;
  std::string why;       // "checkpoint slot 1 (step 3000) fails its checksum"
};

// What `run --resume` needs from a run's file. Throws IoError when it cannot be read.
struct StoredRun {
  std::string status, message;  // /parameters/run_status, as stored
  long last_step = 0;
  std::string scene_path, scene_yaml_resolved;
  double chute_length = 0;
  std::vector<double> flow_radius, flow_mass, flow_inertia, bed_x, bed_y, bed_radius;
  std::vector<long> energy_steps, frame_steps;  // as stored (may run past the checkpoints)
  std::string run_id;  // /parameters@run_id ("" in files older than it)
  // Slots whose checksum holds and that this run wrote, newest first; only the newest holds its
  // arrays. The other finished slots are in slot_troubles.
  std::vector<CheckpointRecord> checkpoints;
  std::vector<SlotTrouble> slot_troubles;
};
StoredRun read_stored_run(const std::string& path);
// A checkpoint of read_stored_run's without its arrays, read again with them (checksum checked).
CheckpointRecord read_checkpoint(const std::string& path, const CheckpointRecord& header);

// Rows of a time series that cannot be read back as written: a chunk that fails its checksum
// (HDF5's Fletcher32), that cannot be read, or that was never written (a failed flush).
struct DamagedRows {
  struct Range {
    std::size_t first, last;  // inclusive
  };
  std::string dataset;
  std::vector<Range> ranges;  // increasing, apart
  std::size_t claimed = 0, written = 0;  // the dataset's extent and the rows in its written chunks
  bool empty() const { return ranges.empty(); }
  void add(std::size_t first, std::size_t end);  // rows [first, end)
};
// The damaged rows among the first `rows` of each named time series (rows past a series' end
// count as damaged too).
std::vector<DamagedRows> damaged_rows(const std::string& path,
                                      const std::vector<std::pair<std::string, std::size_t>>& series_rows);
// A time series' extent against the rows in its written chunks.
struct SeriesExtent {
  std::string dataset;
  std::size_t claimed = 0, written = 0, limit = 0;
};
// The named series whose extent is past the given rows, their limit (missing ones are left out).
std::vector<SeriesExtent> series_longer_than(const std::string& path,
                                             const std::vector<std::pair<std::string, std::size_t>>& series_rows);
// Every chunked dataset of the file, all its rows.
struct FileCheck {
  std::size_t datasets = 0, rows = 0;  // checked (rows: those in written chunks)
  std::vector<DamagedRows> damaged;
};
FileCheck check_every_series(const std::string& path);
// "frames 3-4 and 9 of /particles/flow/velocity/value; ..." for a message.
std::string describe_damage(const std::vector<DamagedRows>& damage);

// A whole numeric dataset of any file, converted to double (tests compare runs bit for bit).
std::vector<double> read_dataset_doubles(const std::string& path, const std::string& dataset);

}  // namespace chute
