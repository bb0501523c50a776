#include "io/disc_reader.hpp"

#include <algorithm>
#include <optional>

#include "core/format.hpp"
#include "core/machine.hpp"
#include "io/h5_toolkit.hpp"

namespace chute {
using namespace h5;
namespace {

// A start file's declared size against the machine, before any per-disc array is allocated: a
// small compressed file may declare more rows than memory holds.
void check_rows_fit(const Ctx& c, hsize_t n) {
  const double need = static_cast<double>(n) * 7 * sizeof(double) * 4;  // the table, the discs and the run after
  if (need > physical_memory_bytes())
    c.fail("declares " + std::to_string(n) + " discs, which need about " + brief(need / 1e9) +
           " GB to start a run from; this machine has " + brief(physical_memory_bytes() / 1e9) + " GB");
}

// The start is the last frame that every per-disc series of the run wrote: rows past a series'
// written chunks (a flush that never reached the disk, a file resized after the run) read as
// zeros.
DiscTable read_chute_output(const Ctx& c, hid_t file) {
  DiscTable t;
  const std::string pos_name = "/particles/flow/position/value";
  OpenDataset pos = open_numeric(c, file, pos_name);
  if (pos.dims.size() != 3 || pos.dims[2] != 2 || pos.dims[0] == 0) {
    if (pos.dims.size() == 3 && pos.dims[0] == 0) c.fail(pos_name + " has no frames (shape " + shape_string(pos.dims) + ")");
    bad_shape(c, pos_name, pos.dims, "(frames >= 1, N, 2)");
  }
  const hsize_t n = pos.dims[1];
  check_rows_fit(c, n);
  const std::string ns = std::to_string(n);
  hsize_t frames = written_rows(c, pos, pos_name);

  const std::string vel_name = "/particles/flow/velocity/value";
  std::optional<OpenDataset> vel;
  if (object_exists(c, file, vel_name)) {
    vel = open_numeric(c, file, vel_name);
    if (vel->dims.size() != 3 || vel->dims[0] == 0 || vel->dims[1] != n || vel->dims[2] != 2) {
      bad_shape(c, vel_name, vel->dims, "(frames >= 1, " + ns + ", 2)");
    }
    frames = std::min(frames, written_rows(c, *vel, vel_name));
  }
  const std::string om_name = "/particles/flow/angular_velocity/value";
  std::optional<OpenDataset> om;
  if (object_exists(c, file, om_name)) {
    om = open_numeric(c, file, om_name);
    if (om->dims.size() != 2 || om->dims[0] == 0 || om->dims[1] != n) {
      bad_shape(c, om_name, om->dims, "(frames >= 1, " + ns + ")");
    }
    frames = std::min(frames, written_rows(c, *om, om_name));
  }
  if (frames == 0) c.fail(pos_name + " has no written frame (shape " + shape_string(pos.dims) + ", no chunk on disk)");
  const hsize_t last = frames - 1;
  read_pair_columns(c, pos, pos_name, last, t.x, t.y);
  if (vel) {
    read_pair_columns(c, *vel, vel_name, last, t.vx, t.vy);
  } else {
    t.vx.assign(n, 0.0);
    t.vy.assign(n, 0.0);
  }
  if (om) t.omega = read_frame(c, *om, om_name, last);
  else t.omega.assign(n, 0.0);
  t.radius = read_vector(c, file, "/particles/flow/radius", n);
  t.mass = read_vector(c, file, "/particles/flow/mass", n);
  return t;
}

DiscTable read_top_level(const Ctx& c, hid_t file) {
  DiscTable t;
  if (!object_exists(c, file, "/position")) {
    c.fail("has neither /particles/flow/position/value (a chute-sim output) nor a top-level dataset "
           "position (N, 2)");
  }
  OpenDataset pos = open_numeric(c, file, "/position");
  if (pos.dims.size() != 2 || pos.dims[1] != 2) bad_shape(c, "position", pos.dims, "(N, 2)");
  const hsize_t n = pos.dims[0];
  check_rows_fit(c, n);
  const std::string ns = std::to_string(n);
  read_pair_columns(c, pos, "position", 0, t.x, t.y);

  if (object_exists(c, file, "/velocity")) {
    OpenDataset vel = open_numeric(c, file, "/velocity");
    if (vel.dims.size() != 2 || vel.dims[0] != n || vel.dims[1] != 2) bad_shape(c, "velocity", vel.dims, "(" + ns + ", 2)");
    read_pair_columns(c, vel, "velocity", 0, t.vx, t.vy);
  } else {
    t.vx.assign(n, 0.0);
    t.vy.assign(n, 0.0);
  }
  if (object_exists(c, file, "/angular_velocity")) {
    OpenDataset om = open_numeric(c, file, "/angular_velocity");
    if (om.dims.size() != 1 || om.dims[0] != n) bad_shape(c, "angular_velocity", om.dims, "(" + ns + ",)");
    t.omega = read_all(c, om, "angular_velocity");
  } else {
    t.omega.assign(n, 0.0);
  }
  t.radius = read_vector(c, file, "/radius", n);
  t.mass = read_vector(c, file, "/mass", n);
  return t;
}

}  // namespace

DiscTable read_discs_hdf5(const std::string& path) {
  const Ctx c(path);
  const Handle file = open_for_reading(c, path);
  if (object_exists(c, file.get(), "/particles/flow/position/value")) return read_chute_output(c, file.get());
  return read_top_level(c, file.get());
}

}  // namespace chute
