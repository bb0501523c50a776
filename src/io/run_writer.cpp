#include "io/run_writer.hpp"

#include <array>
#include <sys/resource.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <random>
#include <stdexcept>
#include <tuple>
#include <type_traits>
#include <variant>

#include "core/utc_time.hpp"
#include "io/checkpoint_checksum.hpp"
#include "io/file_identity.hpp"
#include "io/h5_toolkit.hpp"
#include "io/layout.hpp"
#include "io/xdmf_writer.hpp"

namespace chute {
using namespace h5;
using layout::kEnergies;
using layout::kLastGoodArrays;
namespace {

void write_box(const Ctx& c, hid_t particles_group, double length) {
  Handle box = make_group(c, particles_group, "box");
  attr_int32(c, box.get(), "dimension", 2);
  attr_strings(c, box.get(), "boundary", {"periodic", "none"});
  const double edges[2] = {length, 0.0};
  Handle ds = dataset_doubles(c, box.get(), "edges", {2}, edges);
  attr_string(c, ds.get(), "unit", "m");
  attr_string(c, ds.get(), "note",
              "x edge: the periodic chute length L; y is unbounded (boundary none) and its edge is unused");
}

// 128 random bits in hex: what tells this run's file, and its checkpoints, from any other's.
std::string fresh_run_id() {
  std::random_device source;
  char text[33];
  std::snprintf(text, sizeof text, "%08x%08x%08x%08x", source(), source(), source(), source());
  return text;
}

// ----- the writer -------------------------------------------------------------------------------

class Hdf5RunWriter final : public RunWriter {
 public:
  Hdf5RunWriter(const std::string& path, bool overwrite, const RunMetadata& meta, const StaticDataView& fixed)
      : ctx_(path) {
    n_ = fixed.flow_radius.size();
    if (fixed.flow_mass.size() != n_ || fixed.flow_inertia.size() != n_) {
      throw std::invalid_argument("StaticData: flow_radius, flow_mass and flow_inertia differ in length");
    }
    const std::size_t nbed = fixed.bed_radius.size();
    if (fixed.bed_x.size() != nbed || fixed.bed_y.size() != nbed) {
      throw std::invalid_argument("StaticData: bed_x, bed_y and bed_radius differ in length");
    }

    // The new file is written under a name of its own beside the output and takes the output's
    // name only once its header is on disk: an existing file is never truncated, and never
    // replaced while another process writes it.
    const std::string staging = staging_path(path, "partial");
    Handle fapl = own_plist(ctx_, H5Pcreate(H5P_FILE_ACCESS), "creating the file access property list");
    file_ = Handle(H5Fcreate(staging.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get()), H5Fclose);
    if (!file_.valid()) {
      remove_staging(staging);  // HDF5 leaves the file it created when it cannot write to it (a full disk)
      ctx_.fail("cannot create the output file (as " + staging + " first)");
    }
    try {
      write_header(meta, fixed);
      flush();
      move_into_place(staging, path, overwrite);
    } catch (...) {
      close_all_noexcept();
      remove_staging(staging);
      throw;
    }
  }

  // Reopens an interrupted run's file (RunWriter::reopen).
  // The run continues in a copy, which replaces the file only once it is truncated to the
  // checkpoint and flushed: a resume that fails (a disk still full, a lock) leaves the file
  // exactly as it was.
  Hdf5RunWriter(const std::string& path, std::size_t energy_rows, std::size_t frame_rows, int kept_slot)
      : ctx_(path), next_slot_(kept_slot == 0 ? 1 : 0) {
    if (locked_by_another_writer(path))
      ctx_.fail("another process is writing it (it holds the file's lock); not resumed");
    const std::string staging = staging_path(path, "resume");
    remove_staging(staging);  // a copy left by a killed resume of this process id
    if (const std::string why = copy_whole_file(path, staging); !why.empty())
      ctx_.fail("cannot copy it to " + staging + " to resume it safely (" + why +
                "; a resume needs room for one more copy of the file)");
    file_ = Handle(H5Fopen(staging.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    if (!file_.valid()) {
      remove_staging(staging);
      ctx_.fail("cannot open it for writing (after a crash that left HDF5's status flag set, `h5clear -s " + path +
                "` clears it)");
    }
    try {
      const hid_t f = file_.get();
      const std::string flow = "/particles/flow/";
      frame_step_ = Series::open(ctx_, f, flow + "position/step", H5T_NATIVE_INT64);
      frame_time_ = Series::open(ctx_, f, flow + "position/time", H5T_NATIVE_DOUBLE);
      position_ = Series::open(ctx_, f, flow + "position/value", H5T_NATIVE_DOUBLE);
      image_series_ = Series::open(ctx_, f, flow + "image/value", H5T_NATIVE_INT32);
      velocity_ = Series::open(ctx_, f, flow + "velocity/value", H5T_NATIVE_DOUBLE);
      angular_velocity_ = Series::open(ctx_, f, flow + "angular_velocity/value", H5T_NATIVE_DOUBLE);
      const std::string energy = std::string("/observables/energy/") + kEnergies[0].name;
      energy_step_ = Series::open(ctx_, f, energy + "/step", H5T_NATIVE_INT64);
      energy_time_ = Series::open(ctx_, f, energy + "/time", H5T_NATIVE_DOUBLE);
      for (std::size_t k = 0; k < kEnergies.size(); ++k)
        energy_value_[k] = Series::open(ctx_, f, std::string("/observables/energy/") + kEnergies[k].name + "/value",
                                        H5T_NATIVE_DOUBLE);
      n_ = position_.inner_size(0);
      for (Series* series : {&frame_step_, &frame_time_, &position_, &image_series_, &velocity_, &angular_velocity_})
        series->truncate(ctx_, frame_rows);
      energy_step_.truncate(ctx_, energy_rows);
      energy_time_.truncate(ctx_, energy_rows);
      for (auto& series : energy_value_) series.truncate(ctx_, energy_rows);
      run_id_ = stored_run_id(ctx_, f);
      run_status_ = own_group(ctx_, H5Gopen2(f, "/parameters/run_status", H5P_DEFAULT), "opening /parameters/run_status");
      attr_string(ctx_, run_status_.get(), "status", std::string(name_of(RunStatus::running)));
      flush();
      move_into_place(staging, path, true);
    } catch (...) {
      close_all_noexcept();
      remove_staging(staging);
      throw;
    }
  }

  ~Hdf5RunWriter() override {
    try {
      close();
    } catch (...) {
      close_all_noexcept();  // a destructor must not throw; the handles are released anyway
    }
  }

  void append_energy(const EnergySample& s) override {
    require_open("append_energy");
    reserve(kEnergies.size() * sizeof(double) + 16);
    const std::int64_t step = s.step;
    const std::array<double, 7> values = {s.kinetic_translational, s.kinetic_rotational, s.elastic,
                                          s.potential_gravity,     s.dissipated_normal,  s.dissipated_tangential,
                                          s.total()};
    energy_step_.append(ctx_, &step);
    energy_time_.append(ctx_, &s.time);
    for (std::size_t i = 0; i < values.size(); ++i) energy_value_[i].append(ctx_, &values[i]);
  }

  void append_frame(const FrameView& f) override {
    require_open("append_frame");
    reserve(f.n * (2 * sizeof(double) + 2 * sizeof(std::int32_t) + 3 * sizeof(double)) + 16);
    if (f.n != n_) {
      throw std::invalid_argument("append_frame: frame has " + std::to_string(f.n) + " discs, the file " +
                                  std::to_string(n_));
    }
    if (n_ > 0 && (!f.x || !f.y || !f.image || !f.vx || !f.vy || !f.omega)) {
      throw std::invalid_argument("append_frame: null data pointer");
    }
    pair_.resize(2 * n_);
    image_.resize(2 * n_);
    const std::int64_t step = f.step;
    frame_step_.append(ctx_, &step);
    frame_time_.append(ctx_, &f.time);
    for (std::size_t i = 0; i < n_; ++i) {
      pair_[2 * i] = f.x[i];
      pair_[2 * i + 1] = f.y[i];
      image_[2 * i] = f.image[i];
      image_[2 * i + 1] = 0;
    }
    position_.append(ctx_, pair_.data());
    image_series_.append(ctx_, image_.data());
    for (std::size_t i = 0; i < n_; ++i) {
      pair_[2 * i] = f.vx[i];
      pair_[2 * i + 1] = f.vy[i];
    }
    velocity_.append(ctx_, pair_.data());
    angular_velocity_.append(ctx_, f.omega);
  }

  void write_run_status(RunStatus status, long last_step, const std::string& message) override {
    require_open("write_run_status");
    attr_string(ctx_, run_status_.get(), "status", std::string(name_of(status)));
    attr_int64(ctx_, run_status_.get(), "last_step", last_step);
    attr_string(ctx_, run_status_.get(), "message", message);
    flush();
  }

  void write_last_good(const FrameView& f) override {
    require_open("write_last_good");
    if (!last_good_.group.valid()) reserve(f.n * 7 * sizeof(double));
    if (f.n != n_)
      throw std::invalid_argument("write_last_good: the state has " + std::to_string(f.n) + " discs, the file " +
                                  std::to_string(n_));
    if (!last_good_.group.valid()) open_last_good();
    LastGood& g = last_good_;
    write_attr(g.step, H5T_NATIVE_INT64, std::int64_t{-1}, "step");  // invalid until the arrays are complete
    overwrite_pairs(g.arrays[0], "position", [&](std::size_t i) { return std::pair{f.x[i], f.y[i]}; });
    overwrite_pairs(g.arrays[1], "image", [&](std::size_t i) { return std::pair{static_cast<double>(f.image[i]), 0.0}; });
    overwrite_pairs(g.arrays[2], "velocity", [&](std::size_t i) { return std::pair{f.vx[i], f.vy[i]}; });
    if (n_ > 0)
      ctx_.check(H5Dwrite(g.arrays[3].get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, f.omega),
                 "writing /last_good/angular_velocity");
    write_attr(g.time, H5T_NATIVE_DOUBLE, f.time, "time");
    write_attr(g.step, H5T_NATIVE_INT64, std::int64_t{f.step}, "step");
    last_good_step_ = f.step;
    last_good_time_ = f.time;
  }

  void write_failure(const FailureRecord& r) override {
    require_open("write_failure");
    if (last_good_step_ < 0) throw std::logic_error("write_failure: no last good state was written");
    Handle g = make_group(ctx_, file_.get(), "failure");
    attr_string(ctx_, g.get(), "guard", std::string(name_of(r.guard)));
    attr_int64(ctx_, g.get(), "trip_step", r.trip_step);
    attr_double(ctx_, g.get(), "value", r.value);
    attr_double(ctx_, g.get(), "limit", r.limit);
    attr_string(ctx_, g.get(), "message", r.message);
    attr_int64(ctx_, g.get(), "last_good_step", last_good_step_);
    attr_double(ctx_, g.get(), "last_good_time", last_good_time_);
    std::vector<double> ids(r.particles.begin(), r.particles.end());
    dataset_doubles(ctx_, g.get(), "particles", {ids.size()}, ids.data());
    last_good_ = {};  // closed before its datasets move
    for (const char* name : kLastGoodArrays)  // links moved: no copy of the state
      ctx_.check(H5Lmove(file_.get(), (std::string("/last_good/") + name).c_str(), g.get(), name, H5P_DEFAULT,
                         H5P_DEFAULT),
                 std::string("moving /last_good/") + name + " to /failure");
    ctx_.check(H5Ldelete(file_.get(), "/last_good", H5P_DEFAULT), "deleting /last_good");
    last_good_step_ = -1;
    flush();
  }

  OutputSink::GroupId declare(const OutputGroup& spec) override {
    require_open("declare");
    const Ctx& c = ctx_;
    Handle g = make_group(c, file_.get(), spec.path);
    write_attributes(g.get(), spec.attributes);
    for (const FixedDataset& d : spec.fixed) {
      Handle ds = dataset_doubles(c, g.get(), d.name, {d.values.size()}, d.values.data());
      describe(ds.get(), d.unit, d.description);
    }
    DeclaredGroup declared;
    declared.spec = spec;
    for (const SeriesSpec& s : spec.series) {
      if (s.ragged && !s.row_shape.empty()) throw std::invalid_argument(spec.path + "/" + s.name + ": a ragged series has no row shape");
      const std::vector<hsize_t> inner(s.row_shape.begin(), s.row_shape.end());
      Series series(c, g.get(), s.name, file_type_of(s.element), memory_type_of(s.element), inner, s.compress);
      describe(series.id(), s.unit, s.description);
      write_attributes(series.id(), s.attributes);
      declared.series.push_back(std::move(series));
    }
    declared_.push_back(std::move(declared));
    return declared_.size() - 1;
  }

  void append(OutputSink::GroupId id, std::span<const Cell> record) override {
    require_open("append");
    std::size_t bytes = 0;
    for (const Cell& cell : record) std::visit([&](auto values) { bytes += values.size_bytes(); }, cell);
    reserve(bytes);
    if (id >= declared_.size()) throw std::invalid_argument("append: no group was declared with id " + std::to_string(id));
    DeclaredGroup& g = declared_[id];
    if (record.size() != g.series.size())
      throw std::invalid_argument("append to " + g.spec.path + ": " + std::to_string(record.size()) + " cells for " +
                                  std::to_string(g.series.size()) + " series");
    for (std::size_t k = 0; k < record.size(); ++k) {
      const SeriesSpec& s = g.spec.series[k];
      std::size_t expected = 1;
      for (std::size_t d : s.row_shape) expected *= d;
      std::visit(
          [&](auto values) {
            using T = typename decltype(values)::value_type;
            if (!holds<T>(s.element))
              throw std::invalid_argument("append to " + g.spec.path + "/" + s.name + ": wrong element type");
            if (s.ragged) {
              g.series[k].append_rows(ctx_, values.data(), values.size());
            } else {
              if (values.size() != expected)
                throw std::invalid_argument("append to " + g.spec.path + "/" + s.name + ": " +
                                            std::to_string(values.size()) + " values for a record of " +
                                            std::to_string(expected));
              g.series[k].append(ctx_, values.data());
            }
          },
          record[k]);
    }
  }

  void set_attributes(const std::string& path, const std::vector<Attribute>& attributes) override {
    require_open("set_attributes");
    const htri_t exists = H5Lexists(file_.get(), path.c_str(), H5P_DEFAULT);
    ctx_.check(exists, "checking for " + path);
    Handle g = exists > 0 ? own_group(ctx_, H5Gopen2(file_.get(), path.c_str(), H5P_DEFAULT), "opening " + path)
                          : make_group(ctx_, file_.get(), path);
    write_attributes(g.get(), attributes);
  }

  void write_checkpoint(const CheckpointRecord& r) override {
    require_open("write_checkpoint");
    if (!slot_written_[next_slot_]) {  // later checkpoints overwrite the slot in place
      std::size_t bytes = r.scalars.size() * sizeof(double) + r.scene_resolved_yaml.size();
      for (const NamedArray& a : r.arrays) bytes += a.size() * sizeof(double);
      reserve(bytes);
    }
    slot_written_[next_slot_] = true;
    const Ctx& c = ctx_;
    const hsize_t rows = r.arrays.size(), n = r.arrays.empty() ? 0 : r.arrays[0].size();
    for (const NamedArray& a : r.arrays)
      if (a.size() != n) throw std::invalid_argument("write_checkpoint: arrays differ in length");
    const htri_t has_group = H5Lexists(file_.get(), "/checkpoint", H5P_DEFAULT);
    c.check(has_group, "checking for /checkpoint");
    if (has_group == 0) {
      Handle g = make_group(c, file_.get(), "checkpoint");
      attr_string(c, g.get(), "note",
                  "the state run --resume continues from, in two slots written in turn; a slot counts "
                  "only if its checksum (FNV-1a over step, arrays, scalars, warnings) holds");
    }
    const std::string slot_name = "/checkpoint/slot" + std::to_string(next_slot_);
    const htri_t has_slot = H5Lexists(file_.get(), slot_name.c_str(), H5P_DEFAULT);
    c.check(has_slot, "checking for " + slot_name);
    Handle slot;
    if (has_slot == 0) {  // created once; later checkpoints overwrite it in place (no growth)
      slot = make_group(c, file_.get(), slot_name);
      std::vector<std::string> names, scalar_names;
      for (const NamedArray& a : r.arrays) names.push_back(a.name);
      for (const auto& [name, v] : r.scalars) scalar_names.push_back(name);
      attr_strings(c, slot.get(), "array_names", names);
      attr_strings(c, slot.get(), "scalar_names", scalar_names);
      dataset_doubles(c, slot.get(), "arrays", {rows, n}, nullptr);
      dataset_doubles(c, slot.get(), "scalars", {r.scalars.size()}, nullptr);
    } else {
      slot = own_group(c, H5Gopen2(file_.get(), slot_name.c_str(), H5P_DEFAULT), "opening " + slot_name);
    }
    std::vector<double> scalars;
    for (const auto& [name, v] : r.scalars) scalars.push_back(v);
    attr_int64(c, slot.get(), "step", -1);  // invalid until the checksum below matches again
    overwrite_rows(slot.get(), "arrays", r.arrays, n);
    overwrite_doubles(slot.get(), "scalars", scalars);
    if (r.has_contact_history) write_contact_history(slot.get(), r.contact_history);
    // The scene is the run's, the same at every checkpoint: written once per slot (a rewritten
    // variable-length string would take new file space at every flush).
    if (!r.scene_resolved_yaml.empty()) {
      const htri_t has_scene = H5Aexists(slot.get(), "scene_resolved_yaml");
      c.check(has_scene, "checking for attribute scene_resolved_yaml of " + slot_name);
      if (has_scene == 0) attr_string(c, slot.get(), "scene_resolved_yaml", r.scene_resolved_yaml);
    }
    if (!run_id_.empty()) {
      const htri_t has_id = H5Aexists(slot.get(), "run_id");
      c.check(has_id, "checking for attribute run_id of " + slot_name);
      if (has_id == 0) attr_string(c, slot.get(), "run_id", run_id_);
    }
    if (r.warnings != written_warnings_[next_slot_]) {  // rarely changes: no heap churn per flush
      replace_attr_strings(c, slot.get(), "warnings", r.warnings);
      written_warnings_[next_slot_] = r.warnings;
    }
    attr_int64(c, slot.get(), "checksum", checksum_of(r, run_id_));
    // Everything up to this checkpoint reaches the disk before the slot says which step it
    // holds: a flush that fails (a full disk) leaves the slot invalid, never a slot that
    // counts rows the disk does not have.
    flush();
    attr_int64(c, slot.get(), "step", r.step);
    next_slot_ = 1 - next_slot_;
    flush();
  }

  void flush() override {
    require_open("flush");
    ctx_.check(H5Fflush(file_.get(), H5F_SCOPE_GLOBAL), "flushing");
    check_still_in_place();
  }

  void close() override {
    if (!file_.valid()) return;
    bool ok = close_objects();
    ok = (file_.reset() >= 0) && ok;
    if (!ok) ctx_.fail("closing the file failed");
    check_still_in_place();
  }

 private:
  void require_open(const char* what) const {
    if (!file_.valid()) throw IoError("HDF5 file '" + ctx_.path() + "': " + what + " after close");
  }

  // Closes every object but the file; false if any close failed.
  bool close_objects() {
    bool ok = true;
    auto done = [&ok](herr_t r) { ok = ok && r >= 0; };
    done(frame_step_.close());
    done(frame_time_.close());
    done(position_.close());
    done(image_series_.close());
    done(velocity_.close());
    done(angular_velocity_.close());
    done(energy_step_.close());
    done(energy_time_.close());
    for (auto& s : energy_value_) done(s.close());
    for (DeclaredGroup& g : declared_)
      for (Series& series : g.series) done(series.close());
    done(run_status_.reset());
    for (Handle* h : {&last_good_.step, &last_good_.time}) done(h->reset());
    for (Handle& h : last_good_.arrays) done(h.reset());
    done(last_good_.group.reset());
    return ok;
  }

  // Stops the run, while the file is still whole, before a write of about `bytes` could take
  // the file past the process's file-size limit (ulimit -f): past it, writes fail part way and
  // leave a file shorter than its own index says, which no reader opens. The margin leaves
  // room for the status and the metadata written at close.
  void reserve(std::size_t bytes) {
    if (size_limit_ == 0) return;
    hsize_t size = 0;
    if (H5Fget_filesize(file_.get(), &size) < 0) {
      H5Eclear2(H5E_DEFAULT);
      return;
    }
    const std::uint64_t margin = 64 * 1024 + 2 * static_cast<std::uint64_t>(bytes);
    if (size + bytes + margin > size_limit_)
      throw IoError("HDF5 file '" + ctx_.path() + "': the next write would take the file past the file-size limit (" +
                    std::to_string(size_limit_) + " bytes, ulimit -f); stopped with the file whole at " +
                    std::to_string(size) + " bytes: raise the limit and continue it with run --resume");
  }

  static std::uint64_t file_size_limit() {
    struct rlimit limit{};
    if (::getrlimit(RLIMIT_FSIZE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return 0;
    return static_cast<std::uint64_t>(limit.rlim_cur);
  }

  // A name beside `path` for the file while it is not yet the output: hidden, and this
  // process's own.
  static std::string staging_path(const std::string& path, const char* why) {
    const std::filesystem::path p(path);
    return (p.parent_path() / ("." + p.filename().string() + "." + why + "-" + std::to_string(::getpid()))).string();
  }

  // A file that never became the output would only mislead.
  static void remove_staging(const std::string& staging) noexcept {
    std::error_code ec;
    std::filesystem::remove(staging, ec);
  }

  // Gives the file at `staging` the output's name. Without `overwrite` an existing output stays
  // (link fails on it); with it, one that another process is writing stays too.
  void move_into_place(const std::string& staging, const std::string& path, bool overwrite) {
    if (overwrite) {
      refuse_unsafe_output(path, {});  // again: the path may name something else since the command began
      if (locked_by_another_writer(path))
        throw IoError("output file " + path + " is being written by another process (it holds the file's lock); "
                      "not replaced");
      if (::rename(staging.c_str(), path.c_str()) != 0)
        throw IoError("cannot move " + staging + " to " + path + ": " + std::strerror(errno));
    } else {
      if (::link(staging.c_str(), path.c_str()) != 0) {
        if (errno == EEXIST) throw IoError(existing_output_refusal(path));
        throw IoError("cannot create " + path + ": " + std::strerror(errno));
      }
      ::unlink(staging.c_str());
    }
    identity_ = identity_of(path);
    // A sidecar left beside the name describes the file just replaced (or removed), not this one:
    // ParaView would show the old run's frames over this file until the run writes its own.
    remove_xdmf_sidecar(path);
  }

  // The run's file must still be the one at its path: a folder removed or a file replaced
  // during the run would otherwise end in a run that reports success with no file.
  void check_still_in_place() const {
    if (!identity_.exists) return;  // not in place yet
    if (!(identity_of(ctx_.path()) == identity_))
      throw IoError("HDF5 file '" + ctx_.path() + "': the output file was removed or replaced while the run wrote it "
                    "(its folder deleted?); what this run wrote since is lost");
  }

  void close_all_noexcept() noexcept {
    close_objects();
    file_.reset();
    H5Eclear2(H5E_DEFAULT);
  }

  // The springs' (i, partner, stretch) rows: their count changes from checkpoint to checkpoint,
  // so the dataset is chunked and resized in place (shrinking frees its chunks for reuse).
  void write_contact_history(hid_t slot, const std::vector<double>& triples) {
    const Ctx& c = ctx_;
    const hsize_t rows = triples.size() / 3;
    const htri_t exists = H5Lexists(slot, "contact_history", H5P_DEFAULT);
    c.check(exists, "checking for contact_history");
    Handle ds;
    if (exists == 0) {
      const hsize_t dims[2] = {rows, 3}, maxdims[2] = {H5S_UNLIMITED, 3}, chunk[2] = {4096, 3};
      Handle space = own_space(c, H5Screate_simple(2, dims, maxdims), "creating the dataspace of contact_history");
      Handle dcpl = own_plist(c, H5Pcreate(H5P_DATASET_CREATE), "creating a dataset property list");
      c.check(H5Pset_chunk(dcpl.get(), 2, chunk), "setting the chunk shape of contact_history");
      ds = own_dataset(c, H5Dcreate2(slot, "contact_history", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, dcpl.get(),
                                     H5P_DEFAULT),
                       "creating dataset contact_history");
      attr_string(c, ds.get(), "columns",
                  "flow disc i, partner (flow disc j, N + bed disc k, or -1: the flat wall), spring stretch (m)");
    } else {
      ds = own_dataset(c, H5Dopen2(slot, "contact_history", H5P_DEFAULT), "opening contact_history");
      const hsize_t dims[2] = {rows, 3};
      c.check(H5Dset_extent(ds.get(), dims), "resizing contact_history");
    }
    if (rows > 0)
      c.check(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, triples.data()),
              "writing contact_history");
  }

  // Rewrites the (arrays, n) checkpoint dataset in place, row by row from each array's own
  // storage, so a checkpoint of a million discs needs no second copy of the state (HDF5
  // converts int32 rows to the stored doubles through its own small buffer).
  void overwrite_rows(hid_t loc, const std::string& name, const std::vector<NamedArray>& arrays, hsize_t n) {
    Handle ds = own_dataset(ctx_, H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "opening dataset " + name);
    Handle space = own_space(ctx_, H5Dget_space(ds.get()), "getting the dataspace of " + name);
    hsize_t dims[2] = {0, 0};
    if (H5Sget_simple_extent_ndims(space.get()) != 2 || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 ||
        dims[0] != arrays.size() || dims[1] != n)
      ctx_.fail("checkpoint dataset " + name + " does not have the run's shape");
    if (n == 0) return;
    Handle row_space = own_space(ctx_, H5Screate_simple(1, &n, nullptr), "creating a row dataspace");
    for (hsize_t k = 0; k < arrays.size(); ++k) {
      const hsize_t start[2] = {k, 0}, count[2] = {1, n};
      ctx_.check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
                 "selecting row " + std::to_string(k) + " of " + name);
      const NamedArray& a = arrays[k];
      if (a.is_interleaved()) {
        write_row_in_blocks(ds.get(), space.get(), k, a, name);
        continue;
      }
      ctx_.check(a.is_int32() ? H5Dwrite(ds.get(), H5T_NATIVE_INT32, row_space.get(), space.get(), H5P_DEFAULT,
                                         a.int32_view.data())
                              : H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, row_space.get(), space.get(), H5P_DEFAULT,
                                         a.data().data()),
                 "writing row " + std::to_string(k) + " of " + name);
    }
  }

  // Row k of a checkpoint dataset from an interleaved array, gathered a block at a time.
  void write_row_in_blocks(hid_t ds, hid_t space, hsize_t k, const NamedArray& a, const std::string& name) {
    std::vector<double> block(std::min<std::size_t>(a.size(), 65536));
    for (std::size_t first = 0; first < a.size(); first += block.size()) {
      const hsize_t count = std::min(block.size(), a.size() - first);
      a.copy_out(first, count, block.data());
      const hsize_t start[2] = {k, first}, extent[2] = {1, count};
      ctx_.check(H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, extent, nullptr),
                 "selecting part of row " + std::to_string(k) + " of " + name);
      Handle memory = own_space(ctx_, H5Screate_simple(1, &count, nullptr), "creating a block dataspace");
      ctx_.check(H5Dwrite(ds, H5T_NATIVE_DOUBLE, memory.get(), space, H5P_DEFAULT, block.data()),
                 "writing row " + std::to_string(k) + " of " + name);
    }
  }

  void overwrite_doubles(hid_t loc, const std::string& name, std::span<const double> values) {
    Handle ds = own_dataset(ctx_, H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "opening dataset " + name);
    Handle space = own_space(ctx_, H5Dget_space(ds.get()), "getting the dataspace of " + name);
    const hssize_t points = H5Sget_simple_extent_npoints(space.get());
    if (points != static_cast<hssize_t>(values.size()))
      ctx_.fail("checkpoint dataset " + name + " holds " + std::to_string(points) + " values, the run " +
                std::to_string(values.size()));
    if (!values.empty())
      ctx_.check(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
                 "writing dataset " + name);
  }

  // Opens /last_good, creating it at the first write_last_good of a run; it stays open, and later
  // writes overwrite it in place (the file does not grow; at 10 writes per 2000 steps of 400
  // discs, opening it each time would cost 3 % of the run). Its datasets are those of /failure,
  // which takes them over.
  void open_last_good() {
    const Ctx& c = ctx_;
    const hid_t f = file_.get();
    const htri_t exists = H5Lexists(f, "/last_good", H5P_DEFAULT);
    c.check(exists, "checking for /last_good");
    LastGood g;
    if (exists > 0) {  // a resumed run's
      g.group = own_group(c, H5Gopen2(f, "/last_good", H5P_DEFAULT), "opening /last_good");
      for (std::size_t k = 0; k < kLastGoodArrays.size(); ++k)
        g.arrays[k] = own_dataset(c, H5Dopen2(g.group.get(), kLastGoodArrays[k], H5P_DEFAULT),
                                  std::string("opening /last_good/") + kLastGoodArrays[k]);
    } else {
      g.group = make_group(c, f, "last_good");
      attr_string(c, g.group.get(), "note",
                  "the last state of the run that passed every guard (attribute step; -1 while it is rewritten), "
                  "kept here instead of in memory; moved to /failure if a guard stops the run");
      for (std::size_t k = 0; k < kLastGoodArrays.size(); ++k)
        g.arrays[k] = dataset_doubles(c, g.group.get(), kLastGoodArrays[k],
                                      k == 3 ? std::vector<hsize_t>{n_} : std::vector<hsize_t>{n_, 2}, nullptr);
      attr_string(c, g.arrays[0].get(), "unit", "m");
      attr_string(c, g.arrays[2].get(), "unit", "m/s");
      attr_string(c, g.arrays[3].get(), "unit", "rad/s");
      attr_int64(c, g.group.get(), "step", -1);
      attr_double(c, g.group.get(), "time", 0.0);
    }
    for (std::size_t k = 0; k < kLastGoodArrays.size(); ++k) {
      Handle space = own_space(c, H5Dget_space(g.arrays[k].get()), "getting the dataspace of /last_good");
      const hssize_t points = H5Sget_simple_extent_npoints(space.get());
      if (points != static_cast<hssize_t>(k == 3 ? n_ : 2 * n_)) c.fail("/last_good does not have the run's shape");
    }
    g.step = own_attr(c, H5Aopen(g.group.get(), "step", H5P_DEFAULT), "opening attribute step of /last_good");
    g.time = own_attr(c, H5Aopen(g.group.get(), "time", H5P_DEFAULT), "opening attribute time of /last_good");
    last_good_ = std::move(g);
  }

  template <class T>
  void write_attr(const Handle& attr, hid_t mem_type, T value, const char* name) {
    ctx_.check(H5Awrite(attr.get(), mem_type, &value), std::string("writing attribute ") + name + " of /last_good");
  }

  // Overwrites the (n_, 2) dataset `ds` with pair(i) for every disc i, a block of rows at a time:
  // the interleaved pairs are never held whole.
  template <class Pair>
  void overwrite_pairs(const Handle& ds, const std::string& name, Pair pair) {
    Handle space = own_space(ctx_, H5Dget_space(ds.get()), "getting the dataspace of " + name);
    constexpr hsize_t kBlockRows = kTargetChunkBytes / (2 * sizeof(double));
    std::vector<double> block(2 * std::min<hsize_t>(n_, kBlockRows));
    for (hsize_t first = 0; first < n_; first += kBlockRows) {
      const hsize_t rows = std::min<hsize_t>(kBlockRows, n_ - first), values = 2 * rows;
      for (hsize_t i = 0; i < rows; ++i) std::tie(block[2 * i], block[2 * i + 1]) = pair(first + i);
      const hsize_t start[2] = {first, 0}, count[2] = {rows, 2};
      ctx_.check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
                 "selecting rows of " + name);
      Handle memory = own_space(ctx_, H5Screate_simple(1, &values, nullptr), "creating a memory dataspace");
      ctx_.check(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, memory.get(), space.get(), H5P_DEFAULT, block.data()),
                 "writing rows of /last_good/" + name);
    }
  }

  static hid_t file_type_of(Element e) {
    return e == Element::f64 ? H5T_IEEE_F64LE : e == Element::i64 ? H5T_STD_I64LE : H5T_STD_I32LE;
  }
  static hid_t memory_type_of(Element e) {
    return e == Element::f64 ? H5T_NATIVE_DOUBLE : e == Element::i64 ? H5T_NATIVE_INT64 : H5T_NATIVE_INT32;
  }
  template <class T>
  static bool holds(Element e) {
    if constexpr (std::is_same_v<T, double>) return e == Element::f64;
    else if constexpr (std::is_same_v<T, std::int64_t>) return e == Element::i64;
    else return e == Element::i32;
  }
  void describe(hid_t object, const std::string& unit, const std::string& description) {
    if (!unit.empty()) attr_string(ctx_, object, "unit", unit);
    if (!description.empty()) attr_string(ctx_, object, "description", description);
  }
  void write_attributes(hid_t object, const std::vector<Attribute>& attributes) {
    for (const Attribute& a : attributes)
      std::visit(
          [&](const auto& v) {
            using V = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<V, std::string>) attr_string(ctx_, object, a.name, v);
            else if constexpr (std::is_same_v<V, double>) attr_double(ctx_, object, a.name, v);
            else if constexpr (std::is_same_v<V, std::int64_t>) attr_int64(ctx_, object, a.name, v);
            else attr_int32(ctx_, object, a.name, v);
          },
          a.value);
  }

  void link(const std::string& target, const std::string& link_name) {
    ctx_.check(H5Lcreate_hard(file_.get(), target.c_str(), file_.get(), link_name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
               "linking " + link_name + " to " + target);
  }

  void write_header(const RunMetadata& meta, const StaticDataView& fixed) {
    const Ctx& c = ctx_;
    const hid_t f = file_.get();

    {  // /h5md
      Handle h5md = make_group(c, f, "h5md");
      attr_numeric(c, h5md.get(), "version", H5T_STD_I32LE, H5T_NATIVE_INT32, std::vector<std::int32_t>{1, 1}, false);
      Handle author = make_group(c, h5md.get(), "author");
      attr_string(c, author.get(), "name", "chute-sim user");
      Handle creator = make_group(c, h5md.get(), "creator");
      attr_string(c, creator.get(), "name", "chute-sim");
      attr_string(c, creator.get(), "version", meta.program_version);
    }

    Handle particles = make_group(c, f, "particles");
    {  // /particles/flow
      Handle flow = make_group(c, particles.get(), "flow");
      write_box(c, flow.get(), meta.chute_length);

      const std::vector<hsize_t> n1 = {n_};
      const std::vector<hsize_t> n2 = {n_, 2};
      {
        Handle g = make_group(c, flow.get(), "position");
        frame_step_ = Series(c, g.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
        frame_time_ = Series(c, g.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, false);
        attr_string(c, frame_time_.id(), "unit", "s");
        position_ = Series(c, g.get(), "value", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, n2, true);
        attr_string(c, position_.id(), "unit", "m");
        attr_string(c, position_.id(), "note", "x wrapped into [0, L); unwrapped x = x + image * L");
      }
      {
        Handle g = make_group(c, flow.get(), "image");
        image_series_ = Series(c, g.get(), "value", H5T_STD_I32LE, H5T_NATIVE_INT32, n2, true);
        attr_string(c, image_series_.id(), "note", "periodic image count; unwrapped x = x + image * L; y column always 0");
      }
      {
        Handle g = make_group(c, flow.get(), "velocity");
        velocity_ = Series(c, g.get(), "value", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, n2, true);
        attr_string(c, velocity_.id(), "unit", "m/s");
      }
      {
        Handle g = make_group(c, flow.get(), "angular_velocity");
        angular_velocity_ = Series(c, g.get(), "value", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, n1, true);
        attr_string(c, angular_velocity_.id(), "unit", "rad/s");
        attr_string(c, angular_velocity_.id(), "note", "counter-clockwise positive");
      }
      for (const char* element : {"image", "velocity", "angular_velocity"}) {
        const std::string base = std::string("/particles/flow/") + element;
        link("/particles/flow/position/step", base + "/step");
        link("/particles/flow/position/time", base + "/time");
      }
      Handle r = dataset_doubles(c, flow.get(), "radius", n1, fixed.flow_radius.data());
      attr_string(c, r.get(), "unit", "m");
      Handle m = dataset_doubles(c, flow.get(), "mass", n1, fixed.flow_mass.data());
      attr_string(c, m.get(), "unit", "kg");
      Handle i = dataset_doubles(c, flow.get(), "moment_of_inertia", n1, fixed.flow_inertia.data());
      attr_string(c, i.get(), "unit", "kg m^2");
    }
    {  // /particles/bed
      Handle bed = make_group(c, particles.get(), "bed");
      attr_string(c, bed.get(), "bed_type", fixed.bed_type);
      write_box(c, bed.get(), meta.chute_length);
      const hsize_t nbed = fixed.bed_radius.size();
      std::vector<double> xy(2 * nbed);
      for (std::size_t k = 0; k < nbed; ++k) {
        xy[2 * k] = fixed.bed_x[k];
        xy[2 * k + 1] = fixed.bed_y[k];
      }
      Handle p = dataset_doubles(c, bed.get(), "position", {nbed, 2}, xy.data());
      attr_string(c, p.get(), "unit", "m");
      Handle r = dataset_doubles(c, bed.get(), "radius", {nbed}, fixed.bed_radius.data());
      attr_string(c, r.get(), "unit", "m");
    }
    {  // /observables/energy
      Handle obs = make_group(c, f, "observables");
      Handle energy = make_group(c, obs.get(), "energy");
      for (std::size_t k = 0; k < kEnergies.size(); ++k) {
        Handle g = make_group(c, energy.get(), kEnergies[k].name);
        attr_string(c, g.get(), "description", kEnergies[k].description);
        if (k == 0) {
          energy_step_ = Series(c, g.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
          energy_time_ = Series(c, g.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, false);
          attr_string(c, energy_time_.id(), "unit", "s");
        } else {
          const std::string first = std::string("/observables/energy/") + kEnergies[0].name;
          const std::string base = std::string("/observables/energy/") + kEnergies[k].name;
          link(first + "/step", base + "/step");
          link(first + "/time", base + "/time");
        }
        energy_value_[k] = Series(c, g.get(), "value", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, false);
        attr_string(c, energy_value_[k].id(), "unit", "J");
      }
    }
    {  // /parameters
      Handle p = make_group(c, f, "parameters");
      attr_string(c, p.get(), "program_version", meta.program_version);
      attr_string(c, p.get(), "integrator", meta.integrator);
      attr_string(c, p.get(), "effect_set", meta.effect_set);
      attr_string(c, p.get(), "kernel", meta.kernel);
      attr_string(c, p.get(), "observables", meta.observables);
      attr_int32(c, p.get(), "threads", meta.threads);
      attr_string(c, p.get(), "scene_path", meta.scene_path);
      attr_string(c, p.get(), "height_origin", meta.height_origin);
      attr_string(c, p.get(), "created_utc", meta.created_utc.empty() ? utc_now() : meta.created_utc);
      attr_string(c, p.get(), "run_id", run_id_);
      attr_double(c, p.get(), "dt_s", meta.dt);
      attr_double(c, p.get(), "chute_length_m", meta.chute_length);
      attr_double(c, p.get(), "angle_deg", meta.angle_deg);
      attr_double(c, p.get(), "gravity_m_s2", meta.gravity);
      dataset_string(c, p.get(), "scene_yaml", meta.scene_yaml_verbatim);
      dataset_string(c, p.get(), "scene_resolved_yaml", meta.scene_yaml_resolved);
      dataset_strings(c, p.get(), "overrides", meta.overrides);
      run_status_ = make_group(c, p.get(), "run_status");
      attr_string(c, run_status_.get(), "status", std::string(name_of(RunStatus::running)));
      attr_int64(c, run_status_.get(), "last_step", 0);
      attr_string(c, run_status_.get(), "message", "");
    }
  }

  Ctx ctx_;
  std::string run_id_ = fresh_run_id();  // a resumed file keeps its own (stored_run_id)
  FileIdentity identity_;  // of the output once it has its name
  std::uint64_t size_limit_ = file_size_limit();  // bytes; 0: none
  std::array<bool, 2> slot_written_ = {false, false};  // by this writer: later writes are in place
  int next_slot_ = 0;
  struct LastGood {
    Handle group;
    std::array<Handle, kLastGoodArrays.size()> arrays;
    Handle step, time;  // its attributes
  };
  LastGood last_good_;  // open once written to
  long last_good_step_ = -1;  // of the state in /last_good; -1: none written by this writer
  double last_good_time_ = 0;
  std::array<std::optional<std::vector<std::string>>, 2> written_warnings_;  // nullopt: not known
  std::size_t n_ = 0;
  Handle file_;
  Series frame_step_, frame_time_, position_, image_series_, velocity_, angular_velocity_;
  Series energy_step_, energy_time_;
  std::array<Series, kEnergies.size()> energy_value_;
  struct DeclaredGroup {
    OutputGroup spec;
    std::vector<Series> series;  // as spec.series
  };
  std::vector<DeclaredGroup> declared_;
  Handle run_status_;
  std::vector<double> pair_;
  std::vector<std::int32_t> image_;
};

}  // namespace

std::unique_ptr<RunWriter> RunWriter::create(const std::string& path, bool overwrite, const RunMetadata& meta,
                                             const StaticDataView& fixed) {
  prepare_hdf5();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::error_code ec;
  if (!overwrite && std::filesystem::exists(path, ec)) throw IoError(existing_output_refusal(path));
  if (overwrite && locked_by_another_writer(path))
    throw IoError("output file " + path + " is being written by another process (it holds the file's lock); "
                  "not replaced");
  return std::make_unique<Hdf5RunWriter>(path, overwrite, meta, fixed);
}

std::unique_ptr<RunWriter> RunWriter::reopen(const std::string& path, std::size_t energy_rows, std::size_t frame_rows,
                                             int kept_slot) {
  prepare_hdf5();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  return std::make_unique<Hdf5RunWriter>(path, energy_rows, frame_rows, kept_slot);
}

}  // namespace chute
