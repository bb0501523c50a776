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

// The steps of a series' rows, as far as they were written (rows past them would read zeros).
std::vector<long> read_steps(const Ctx& c, hid_t file, const std::string& name) {
  OpenDataset d = open_numeric(c, file, name);
  if (d.dims.size() != 1) bad_shape(c, name, d.dims, "(frames,)");
  std::vector<long> out;
  for (double v : read_first_rows(c, d, name, written_rows(c, d, name))) out.push_back(static_cast<long>(v));
  return out;
}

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

// A finished slot read back: its record when its checksum holds and the file's run wrote it,
// else why not (nothing for a slot that is missing or unfinished). The arrays are read one at a
// time into their own vectors, and kept only when `keep_arrays`: a slot at 10^6 Gear discs holds
// 190 MB, which a resume needs once, not twice (both slots) nor with a staging copy.
struct SlotReading {
  std::optional<CheckpointRecord> record;
  std::optional<SlotTrouble> trouble;
};

SlotReading read_checkpoint_slot(const Ctx& c, hid_t file, int slot, bool keep_arrays, const std::string& run_id) {
  const std::string name = "/checkpoint/slot" + std::to_string(slot);
  const std::optional<Handle> finished = open_finished_slot(c, file, slot);
  if (!finished) return {};
  const Handle& g = *finished;
  CheckpointRecord r;
  r.slot = slot;
  r.step = read_attr_int64(c, g.get(), "step");
  const std::string slot_named = "checkpoint slot " + std::to_string(slot);
  if (r.step < 0) return {std::nullopt, SlotTrouble{slot, SlotTrouble::Kind::rewriting, slot_named + " was being rewritten when the run stopped"}};
  const std::vector<std::string> names = read_attr_strings(c, g.get(), "array_names");
  const std::vector<std::string> scalar_names = read_attr_strings(c, g.get(), "scalar_names");
  r.warnings = read_attr_strings(c, g.get(), "warnings");
  r.scene_resolved_yaml = read_attr_string_if_any(c, g.get(), "scene_resolved_yaml");
  r.run_id = read_attr_string_if_any(c, g.get(), "run_id");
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
  add_run_id(sum, r.run_id);
  const std::string at_step = slot_named + " (step " + std::to_string(r.step) + ")";
  if (read_attr_int64(c, g.get(), "checksum") != sum.value())
    return {std::nullopt, SlotTrouble{slot, SlotTrouble::Kind::damaged, at_step + " fails its checksum"}};
  if (r.run_id != run_id)
    return {std::nullopt,
            SlotTrouble{slot, SlotTrouble::Kind::foreign,
                        at_step + " was written by another run (its run id " + (r.run_id.empty() ? "none" : r.run_id) +
                            ", this file's " + (run_id.empty() ? "none" : run_id) + "): copied from another file"}};
  return {std::move(r), std::nullopt};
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
  run.run_id = stored_run_id(c, f);
  bool kept = false;
  for (int slot : slots) {
    SlotReading reading = read_checkpoint_slot(c, f, slot, !kept, run.run_id);
    if (reading.trouble) run.slot_troubles.push_back(std::move(*reading.trouble));
    if (!reading.record) continue;
    kept = true;
    run.checkpoints.push_back(std::move(*reading.record));
  }
  std::sort(run.checkpoints.begin(), run.checkpoints.end(),
            [](const CheckpointRecord& a, const CheckpointRecord& b) { return a.step > b.step; });
  return run;
}

namespace {

// Whether rows [first, first + count) of chunked dataset `d` read back: each chunk they lie in
// was written (an unwritten chunk reads as zeros without an error) and passes its checksum.
bool rows_read_back(const OpenDataset& d, hsize_t first, hsize_t count, const std::vector<hsize_t>& chunk,
                    std::vector<double>& block) {
  const std::size_t rank = d.dims.size();
  std::vector<hsize_t> offset(rank, 0);
  offset[0] = first;
  bool stored = true;
  auto check_chunks = [&](auto&& self, std::size_t dim) -> void {
    if (!stored) return;
    if (dim == rank) {
      hsize_t bytes = 0;
      stored = H5Dget_chunk_storage_size(d.ds.get(), offset.data(), &bytes) >= 0 && bytes > 0;
      return;
    }
    for (hsize_t o = 0; o < d.dims[dim]; o += chunk[dim]) {
      offset[dim] = o;
      self(self, dim + 1);
    }
  };
  check_chunks(check_chunks, 1);
  if (!stored) {
    H5Eclear2(H5E_DEFAULT);
    return false;
  }
  hsize_t values = count;
  for (std::size_t k = 1; k < rank; ++k) values *= d.dims[k];
  block.resize(values);
  std::vector<hsize_t> start(rank, 0), extent_block = d.dims;
  start[0] = first, extent_block[0] = count;
  const hid_t file_space = H5Dget_space(d.ds.get());
  const hid_t memory = H5Screate_simple(1, &values, nullptr);
  const bool read = file_space >= 0 && memory >= 0 &&
                    H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, extent_block.data(),
                                        nullptr) >= 0 &&
                    H5Dread(d.ds.get(), H5T_NATIVE_DOUBLE, memory, file_space, H5P_DEFAULT, block.data()) >= 0;
  if (memory >= 0) H5Sclose(memory);
  if (file_space >= 0) H5Sclose(file_space);
  H5Eclear2(H5E_DEFAULT);
  return read;
}

// The damaged rows among the first `rows` of dataset `name` (all of them when rows is npos),
// read a chunk's rows at a time; rows past its written chunks are damaged without being read.
DamagedRows damaged_rows_of(const Ctx& c, hid_t file, const std::string& name, std::size_t rows) {
  const OpenDataset d = open_numeric(c, file, name);
  const hsize_t extent = d.dims.empty() ? 0 : d.dims[0];
  const hsize_t wanted = rows == static_cast<std::size_t>(-1) ? extent : rows;
  const hsize_t written = written_rows(c, d, name);
  DamagedRows out{name, {}, extent, written};
  const hsize_t readable = std::min(wanted, written);
  Handle dcpl = own_plist(c, H5Dget_create_plist(d.ds.get()), "getting the creation properties of " + name);
  if (!d.dims.empty() && H5Pget_layout(dcpl.get()) == H5D_CHUNKED) {
    const int rank = static_cast<int>(d.dims.size());
    std::vector<hsize_t> chunk(d.dims.size(), 0);
    c.check(H5Pget_chunk(dcpl.get(), rank, chunk.data()), "getting the chunk shape of " + name);
    hsize_t per_row = 1;
    for (std::size_t k = 1; k < d.dims.size(); ++k) per_row *= d.dims[k];
    std::vector<double> block;
    for (hsize_t first = 0; first < readable && per_row > 0; first += chunk[0]) {
      const hsize_t count = std::min<hsize_t>(chunk[0], readable - first);
      if (!rows_read_back(d, first, count, chunk, block)) out.add(first, first + count);
    }
  }
  out.add(readable, wanted);  // never written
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
      out.push_back({name, {}, 0, 0});
      out.back().add(0, rows);
      continue;
    }
    DamagedRows d = damaged_rows_of(c, file.get(), name, rows);
    if (!d.empty()) out.push_back(std::move(d));
  }
  return out;
}

std::vector<SeriesExtent> series_longer_than(const std::string& path,
                                             const std::vector<std::pair<std::string, std::size_t>>& series_rows) {
  const Ctx c(path);
  Handle file = open_for_reading(c, path);
  std::vector<SeriesExtent> out;
  for (const auto& [name, rows] : series_rows) {
    if (!object_exists(c, file.get(), name)) continue;
    const OpenDataset d = open_numeric(c, file.get(), name);
    const std::size_t claimed = d.dims.empty() ? 0 : d.dims[0];
    if (claimed > rows) out.push_back({name, claimed, written_rows(c, d, name), rows});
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
    ++check.datasets;
    check.rows += std::min(d.written, d.claimed);
    if (!d.empty()) check.damaged.push_back(std::move(d));
  }
  return check;
}

void DamagedRows::add(std::size_t first, std::size_t end) {
  if (first >= end) return;
  if (!ranges.empty() && ranges.back().last + 1 == first) ranges.back().last = end - 1;
  else ranges.push_back({first, end - 1});
}

std::string describe_damage(const std::vector<DamagedRows>& damage) {
  std::string out;
  for (const DamagedRows& d : damage) {
    std::string list;
    std::size_t count = 0;
    for (const DamagedRows::Range& r : d.ranges) {
      if (!list.empty()) list += ", ";
      list += std::to_string(r.first);
      if (r.last > r.first) list.append("-").append(std::to_string(r.last));
      count += r.last - r.first + 1;
    }
    if (!out.empty()) out += "; ";
    out.append(count == 1 ? "row " : "rows ").append(list).append(" of ").append(d.dataset);
    if (d.written < d.claimed)
      out += " (it claims " + std::to_string(d.claimed) + " rows, its written chunks hold " +
             std::to_string(d.written) + ")";
  }
  return out;
}

CheckpointRecord read_checkpoint(const std::string& path, const CheckpointRecord& header) {
  const Ctx c(path);
  Handle file = open_for_reading(c, path);
  std::optional<CheckpointRecord> r =
      read_checkpoint_slot(c, file.get(), header.slot, true, stored_run_id(c, file.get())).record;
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
