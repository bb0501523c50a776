#include "io/run_reader.hpp"

#include <algorithm>
#include <array>
#include <optional>

#include "io/checkpoint_checksum.hpp"
#include "io/h5_toolkit.hpp"
#include "io/layout.hpp"

namespace chute {
using namespace h5;
namespace {

std::vector<long> read_steps(const Ctx& c, hid_t file, const std::string& name) {
  OpenDataset d = open_numeric(c, file, name);
  if (d.dims.size() != 1) bad_shape(c, name, d.dims, "(frames,)");
  std::vector<long> out;
  for (double v : read_all(c, d, name)) out.push_back(static_cast<long>(v));
  return out;
}

// One checkpoint slot, or nullopt when it is missing, unfinished or fails its checksum. The
// arrays are read one at a time into their own vectors, and kept only when `keep_arrays`: a
// slot at 10^6 Gear discs holds 190 MB, which a resume needs once, not twice (both slots) nor
// with a staging copy.
// A slot's group when the writer finished its attributes (the last thing it writes), else nullopt.
std::optional<Handle> open_finished_slot(const Ctx& c, hid_t file, int slot) {
  const std::string name = "/checkpoint/slot" + std::to_string(slot);
  if (!object_exists(c, file, name)) return std::nullopt;
  Handle g = own_group(c, H5Gopen2(file, name.c_str(), H5P_DEFAULT), "opening " + name);
  for (const char* attr : {"step", "checksum", "array_names", "scalar_names", "warnings"}) {
    const htri_t has = H5Aexists(g.get(), attr);
    c.check(has, "checking for attribute " + std::string(attr));
    if (has == 0) return std::nullopt;
  }
  return g;
}

// The step a finished slot holds (nothing is checked but its attributes), else -1.
long slot_step(const Ctx& c, hid_t file, int slot) {
  const std::optional<Handle> g = open_finished_slot(c, file, slot);
  return g ? static_cast<long>(read_attr_int64(c, g->get(), "step")) : -1;
}

std::optional<CheckpointRecord> read_checkpoint_slot(const Ctx& c, hid_t file, int slot, bool keep_arrays) {
  const std::string name = "/checkpoint/slot" + std::to_string(slot);
  const std::optional<Handle> finished = open_finished_slot(c, file, slot);
  if (!finished) return std::nullopt;
  const Handle& g = *finished;
  CheckpointRecord r;
  r.slot = slot;
  r.step = read_attr_int64(c, g.get(), "step");
  if (r.step < 0) return std::nullopt;
  const std::vector<std::string> names = read_attr_strings(c, g.get(), "array_names");
  const std::vector<std::string> scalar_names = read_attr_strings(c, g.get(), "scalar_names");
  r.warnings = read_attr_strings(c, g.get(), "warnings");
  OpenDataset arrays = open_numeric(c, file, name + "/arrays");
  if (arrays.dims.size() != 2 || arrays.dims[0] != names.size()) bad_shape(c, name + "/arrays", arrays.dims, "(arrays, N)");
  const std::vector<double> scalars = read_vector(c, file, name + "/scalars", scalar_names.size());
  for (std::size_t k = 0; k < scalar_names.size(); ++k) r.scalars.emplace_back(scalar_names[k], scalars[k]);
  Checksum sum;
  add_step(sum, r.step);
  const hsize_t n = arrays.dims[1];
  Handle fspace = own_space(c, H5Dget_space(arrays.ds.get()), "getting the dataspace of " + name + "/arrays");
  Handle mspace = own_space(c, H5Screate_simple(1, &n, nullptr), "creating a memory dataspace");
  for (std::size_t k = 0; k < names.size(); ++k) {
    NamedArray a{names[k], std::vector<double>(n)};
    if (n > 0) {
      const hsize_t start[2] = {k, 0}, count[2] = {1, n};
      c.check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
              "selecting array " + names[k] + " of " + name);
      c.check(H5Dread(arrays.ds.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, a.values.data()),
              "reading array " + names[k] + " of " + name);
    }
    add_array(sum, a);
    if (keep_arrays) r.arrays.push_back(std::move(a));
  }
  add_scalars_and_warnings(sum, r);
  if (read_attr_int64(c, g.get(), "checksum") != sum.value()) return std::nullopt;
  return r;
}

}  // namespace

StoredRun read_stored_run(const std::string& path) {
  const Ctx c(path);
  Handle file = open_for_reading(c, path);
  const hid_t f = file.get();
  if (!object_exists(c, f, "/parameters/run_status") || !object_exists(c, f, "/particles/flow/position/value"))
    c.fail("is not a chute-sim output (no /parameters/run_status or /particles/flow)");
  StoredRun run;
  {
    Handle status = own_group(c, H5Gopen2(f, "/parameters/run_status", H5P_DEFAULT), "opening /parameters/run_status");
    run.status = read_attr_string(c, status.get(), "status");
    run.message = read_attr_string(c, status.get(), "message");
    run.last_step = static_cast<long>(read_attr_int64(c, status.get(), "last_step"));
  }
  {
    Handle p = own_group(c, H5Gopen2(f, "/parameters", H5P_DEFAULT), "opening /parameters");
    run.scene_path = read_attr_string(c, p.get(), "scene_path");
    Handle length = own_attr(c, H5Aopen(p.get(), "chute_length_m", H5P_DEFAULT), "opening attribute chute_length_m");
    c.check(H5Aread(length.get(), H5T_NATIVE_DOUBLE, &run.chute_length), "reading attribute chute_length_m");
    run.scene_yaml_resolved = read_dataset_string(c, p.get(), "scene_resolved_yaml");
  }
  OpenDataset radius = open_numeric(c, f, "/particles/flow/radius");
  if (radius.dims.size() != 1) bad_shape(c, "/particles/flow/radius", radius.dims, "(N,)");
  const hsize_t n = radius.dims[0];
  run.flow_radius = read_all(c, radius, "/particles/flow/radius");
  run.flow_mass = read_vector(c, f, "/particles/flow/mass", n);
  run.flow_inertia = read_vector(c, f, "/particles/flow/moment_of_inertia", n);
  OpenDataset bed = open_numeric(c, f, "/particles/bed/position");
  if (bed.dims.size() != 2 || bed.dims[1] != 2) bad_shape(c, "/particles/bed/position", bed.dims, "(Nbed, 2)");
  read_pair_columns(c, bed, "/particles/bed/position", 0, run.bed_x, run.bed_y);
  run.bed_radius = read_vector(c, f, "/particles/bed/radius", bed.dims[0]);
  run.energy_steps = read_steps(c, f, layout::kEnergyStepPath);
  run.frame_steps = read_steps(c, f, "/particles/flow/position/step");
  // Newest slot first. The first whose checksum holds keeps its arrays (a resume nearly always
  // continues from it: it is read once); the other is only checked.
  std::array<int, 2> slots = {0, 1};
  if (slot_step(c, f, 1) > slot_step(c, f, 0)) slots = {1, 0};
  bool kept = false;
  for (int slot : slots)
    if (auto r = read_checkpoint_slot(c, f, slot, !kept)) {
      kept = true;
      run.checkpoints.push_back(std::move(*r));
    }
  std::sort(run.checkpoints.begin(), run.checkpoints.end(),
            [](const CheckpointRecord& a, const CheckpointRecord& b) { return a.step > b.step; });
  return run;
}

CheckpointRecord read_checkpoint(const std::string& path, const CheckpointRecord& header) {
  const Ctx c(path);
  Handle file = open_for_reading(c, path);
  std::optional<CheckpointRecord> r = read_checkpoint_slot(c, file.get(), header.slot, true);
  if (!r || r->step != header.step)
    c.fail("checkpoint slot " + std::to_string(header.slot) + " (step " + std::to_string(header.step) +
           ") changed while it was being read");
  return std::move(*r);
}

std::vector<double> read_dataset_doubles(const std::string& path, const std::string& dataset) {
  const Ctx c(path);
  Handle file = open_for_reading(c, path);
  if (!object_exists(c, file.get(), dataset)) c.fail("has no dataset " + dataset);
  return read_all(c, open_numeric(c, file.get(), dataset), dataset);
}

}  // namespace chute
