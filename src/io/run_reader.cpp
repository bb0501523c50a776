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
  const htri_t has_scene = H5Aexists(g.get(), "scene_resolved_yaml");
  c.check(has_scene, "checking for attribute scene_resolved_yaml");
  if (has_scene > 0) r.scene_resolved_yaml = read_attr_string(c, g.get(), "scene_resolved_yaml");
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
  if (object_exists(c, file, name + "/contact_history")) {
    OpenDataset history = open_numeric(c, file, name + "/contact_history");
    if (history.dims.size() != 2 || history.dims[1] != 3)
      bad_shape(c, name + "/contact_history", history.dims, "(contacts, 3)");
    r.has_contact_history = true;
    r.contact_history = read_all(c, history, name + "/contact_history");
    add_contact_history(sum, r);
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

namespace {

// The damaged rows among the first `rows` of dataset `name` (all of them when rows is npos),
// read a chunk's rows at a time.
DamagedRows damaged_rows_of(const Ctx& c, hid_t file, const std::string& name, std::size_t rows) {
  DamagedRows out{name, {}};
  Handle ds = own_dataset(c, H5Dopen2(file, name.c_str(), H5P_DEFAULT), "opening dataset " + name);
  Handle space = own_space(c, H5Dget_space(ds.get()), "getting the dataspace of " + name);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  c.check(rank, "getting the rank of " + name);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank)), chunk(static_cast<std::size_t>(rank), 0);
  if (rank > 0) c.check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "getting the shape of " + name);
  const hsize_t extent = rank > 0 ? dims[0] : 0;
  const hsize_t wanted = rows == static_cast<std::size_t>(-1) ? extent : rows;
  for (hsize_t k = extent; k < wanted; ++k) out.rows.push_back(k);  // never written
  Handle dcpl = own_plist(c, H5Dget_create_plist(ds.get()), "getting the creation properties of " + name);
  if (rank == 0 || H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return out;
  c.check(H5Pget_chunk(dcpl.get(), rank, chunk.data()), "getting the chunk shape of " + name);
  hsize_t per_row = 1;
  for (int d = 1; d < rank; ++d) per_row *= dims[static_cast<std::size_t>(d)];
  std::vector<double> block;
  for (hsize_t first = 0; first < std::min(wanted, extent); first += chunk[0]) {
    const hsize_t count = std::min<hsize_t>(chunk[0], std::min(wanted, extent) - first);
    bool damaged = false;
    // Every chunk of the block written? (An unwritten chunk reads as zeros without an error.)
    std::vector<hsize_t> offset(static_cast<std::size_t>(rank), 0);
    offset[0] = first;
    auto check_chunks = [&](auto&& self, int d) -> void {
      if (damaged) return;
      if (d == rank) {
        hsize_t bytes = 0;
        if (H5Dget_chunk_storage_size(ds.get(), offset.data(), &bytes) < 0 || bytes == 0) damaged = true;
        return;
      }
      for (hsize_t o = 0; o < dims[static_cast<std::size_t>(d)]; o += chunk[static_cast<std::size_t>(d)]) {
        offset[static_cast<std::size_t>(d)] = o;
        self(self, d + 1);
      }
    };
    if (per_row > 0) check_chunks(check_chunks, 1);
    if (!damaged && per_row > 0) {
      block.resize(count * per_row);
      std::vector<hsize_t> start(static_cast<std::size_t>(rank), 0), extent_block = dims;
      start[0] = first, extent_block[0] = count;
      Handle file_space = own_space(c, H5Dget_space(ds.get()), "getting the dataspace of " + name);
      const hsize_t values = count * per_row;
      Handle memory = own_space(c, H5Screate_simple(1, &values, nullptr), "creating a memory dataspace");
      damaged = H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, extent_block.data(),
                                    nullptr) < 0 ||
                H5Dread(ds.get(), H5T_NATIVE_DOUBLE, memory.get(), file_space.get(), H5P_DEFAULT, block.data()) < 0;
      H5Eclear2(H5E_DEFAULT);
    }
    if (damaged)
      for (hsize_t k = first; k < first + count; ++k) out.rows.push_back(k);
  }
  std::sort(out.rows.begin(), out.rows.end());
  return out;
}

herr_t collect_chunked(hid_t object, const char* name, const H5O_info_t* info, void* names) {
  if (info->type != H5O_TYPE_DATASET) return 0;
  const hid_t ds = H5Dopen2(object, name, H5P_DEFAULT);
  if (ds < 0) return 0;
  const hid_t dcpl = H5Dget_create_plist(ds);
  if (dcpl >= 0 && H5Pget_layout(dcpl) == H5D_CHUNKED)
    static_cast<std::vector<std::string>*>(names)->push_back(std::string("/") + name);
  if (dcpl >= 0) H5Pclose(dcpl);
  H5Dclose(ds);
  return 0;
}

}  // namespace

std::vector<DamagedRows> damaged_rows(const std::string& path,
                                      const std::vector<std::pair<std::string, std::size_t>>& series_rows) {
  const Ctx c(path);
  Handle file = open_for_reading(c, path);
  std::vector<DamagedRows> out;
  for (const auto& [name, rows] : series_rows) {
    if (rows == 0) continue;
    if (!object_exists(c, file.get(), name)) {
      out.push_back({name, {}});
      for (std::size_t k = 0; k < rows; ++k) out.back().rows.push_back(k);
      continue;
    }
    DamagedRows d = damaged_rows_of(c, file.get(), name, rows);
    if (!d.rows.empty()) out.push_back(std::move(d));
  }
  return out;
}

FileCheck check_every_series(const std::string& path) {
  const Ctx c(path);
  Handle file = open_for_reading(c, path);
  std::vector<std::string> names;
  c.check(H5Ovisit2(file.get(), H5_INDEX_NAME, H5_ITER_NATIVE, collect_chunked, &names, H5O_INFO_BASIC),
          "listing the datasets");
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());  // hard links name a dataset twice
  FileCheck check;
  for (const std::string& name : names) {
    DamagedRows d = damaged_rows_of(c, file.get(), name, static_cast<std::size_t>(-1));
    OpenDataset o = open_numeric(c, file.get(), name);
    ++check.datasets;
    check.rows += o.dims.empty() ? 0 : o.dims[0];
    if (!d.rows.empty()) check.damaged.push_back(std::move(d));
  }
  return check;
}

std::string describe_damage(const std::vector<DamagedRows>& damage) {
  std::string out;
  for (const DamagedRows& d : damage) {
    std::string ranges;
    for (std::size_t k = 0; k < d.rows.size();) {
      std::size_t last = k;
      while (last + 1 < d.rows.size() && d.rows[last + 1] == d.rows[last] + 1) ++last;
      if (!ranges.empty()) ranges += ", ";
      ranges += std::to_string(d.rows[k]);
      if (last > k) ranges.append("-").append(std::to_string(d.rows[last]));
      k = last + 1;
    }
    if (!out.empty()) out += "; ";
    out.append(d.rows.size() == 1 ? "row " : "rows ").append(ranges).append(" of ").append(d.dataset);
  }
  return out;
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
