// The run's HDF5 output file and reading discs from HDF5. The only translation unit that
// includes hdf5.h (HDF5 C API, 1.10; libver bounds left at the default, no SWMR).
//
// ---------------------------------------------------------------------------------------------
// Output file layout (H5MD 1.1 conventions; every string is a variable-length UTF-8 string;
// "unit" attributes are strings; "frames" grows by one per append; N = flowing discs,
// Nbed = fixed bed discs, L = fitted chute length in m)
//
// /h5md                                  attr version = int32[2] {1, 1}
//   author                               attr name = "chute-sim user"
//   creator                              attr name = "chute-sim", version = program version
// /particles
//   flow                                 the flowing discs
//     box                                attr dimension = int32 2,
//                                        attr boundary = string[2] {"periodic", "none"}
//       edges        double[2] {L, 0}    attr unit "m", attr note (y edge unbounded, unused)
//     position/step  int64 (frames)      simulation step of each frame
//     position/time  double (frames)     attr unit "s"
//     position/value double (frames,N,2) attr unit "m"; x wrapped into [0, L)
//     image/{step,time}                  hard links to position/{step,time}
//     image/value    int32 (frames,N,2)  periodic image count; unwrapped x = x + image*L;
//                                        the y column is always 0
//     velocity/{step,time}               hard links to position/{step,time}
//     velocity/value double (frames,N,2) attr unit "m/s"
//     angular_velocity/{step,time}       hard links to position/{step,time}
//     angular_velocity/value double (frames,N)  attr unit "rad/s", counter-clockwise positive
//     radius             double (N)      attr unit "m"
//     mass               double (N)      attr unit "kg"
//     moment_of_inertia  double (N)      attr unit "kg m^2"
//   bed                                  the fixed bed discs; attr bed_type (string)
//     box                                as /particles/flow/box
//     position           double (Nbed,2) attr unit "m" (Nbed may be 0: shape (0, 2))
//     radius             double (Nbed)   attr unit "m"
// /observables/energy/<name>             <name> in kinetic_translational, kinetic_rotational,
//                                        elastic, potential_gravity, dissipated_normal,
//                                        dissipated_tangential, total; attr description
//     step   int64 (frames)              in kinetic_translational; hard links in the others
//     time   double (frames)             attr unit "s"; shared the same way
//     value  double (frames)             attr unit "J"; total = sum of the six others
// /parameters                            attrs program_version, integrator, effect_set, kernel,
//                                        scene_path, height_origin, created_utc (strings);
//                                        dt_s, chute_length_m, angle_deg, gravity_m_s2 (double)
//   scene_yaml           string (scalar) the scene file, verbatim
//   scene_resolved_yaml  string (scalar) every key after defaults and --set overrides
//   overrides            string (n)      the --set arguments in order (may have n = 0)
//   run_status                           attrs status (string: "running" while the run is
//                                        going, then "completed" | "numerical_failure" |
//                                        "interrupted" | "io_failure"), last_step (int64),
//                                        message (string)
// /last_good                             attrs step (int64; -1 while it is rewritten), time, note:
//                                        the last state that passed every guard, overwritten in
//                                        place at step 0, at every checkpoint and at the first
//                                        chunk end 200 steps after the last (so it is at most 400
//                                        steps behind); the run keeps no copy in memory
//   position, velocity  double (N,2)     attr unit "m", "m/s"
//   image               double (N,2)     periodic image count as in /particles/flow; y column 0
//   angular_velocity    double (N)       attr unit "rad/s"
// /failure                               only after a guard stopped the run: attrs guard, trip_step,
//                                        value, limit, message, last_good_step, last_good_time;
//                                        particles double (k); /last_good's four datasets, moved
//                                        here (then /last_good is gone)
//
// Storage: time-series datasets are chunked and extendible in the frame dimension. Trajectory
// values use shuffle + deflate level 1 with chunks of exactly one frame (for large N split along
// the disc dimension, at most 512 KiB), so no compressed chunk is ever rewritten;
// step/time and the energy series are uncompressed with 1024-frame chunks. The file is
// flushed right after the metadata and static data are written, and after every run status
// update.
//
// Reading discs (read_discs_hdf5, e.g. an initial state from a file): a chute-sim output gives
// the last frame of /particles/flow/{position,velocity,angular_velocity}/value (wrapped x) with
// /particles/flow/{radius,mass}; any other HDF5 file must hold top-level datasets position (N,2),
// radius (N), mass (N) and optionally velocity (N,2) and angular_velocity (N) (missing: zeros).
// Any numeric type is accepted (converted to double).
// ---------------------------------------------------------------------------------------------

#include "io/hdf5_io.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <ctime>
#include <filesystem>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <tuple>
#include <utility>

#include "core/errors.hpp"

namespace chute {
namespace {

constexpr hid_t kInvalidId = -1;
constexpr hsize_t kTargetChunkBytes = 512 * 1024;
constexpr hsize_t kMaxChunkFrames = 1024;
// The datasets of /last_good and so of /failure.
constexpr std::array<const char*, 4> kLastGoodArrays = {"position", "image", "velocity", "angular_velocity"};

// ----- error handling -------------------------------------------------------------------------

herr_t collect_innermost(unsigned n, const H5E_error2_t* err, void* client) {
  if (n == 0 && err != nullptr && err->desc != nullptr) {
    *static_cast<std::string*>(client) = err->desc;
  }
  return 0;
}

// The most specific message on HDF5's error stack (empty when there is none); clears the stack.
std::string hdf5_detail() {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, collect_innermost, &detail);
  H5Eclear2(H5E_DEFAULT);
  // A failed write's description embeds ctime() output, newline included: keep messages on one line.
  std::replace(detail.begin(), detail.end(), '\n', ' ');
  return detail;
}

// Names the file in every message; check() throws IoError when HDF5 reports a failure.
class Ctx {
 public:
  explicit Ctx(std::string path) : path_(std::move(path)) {}
  const std::string& path() const { return path_; }

  [[noreturn]] void fail(const std::string& what) const {
    std::string msg = "HDF5 file '" + path_ + "': " + what;
    const std::string detail = hdf5_detail();
    if (!detail.empty()) msg += " (HDF5: " + detail + ")";
    throw IoError(msg);
  }
  // herr_t and htri_t: negative means failure.
  herr_t check(herr_t status, const std::string& what) const {
    if (status < 0) fail(what + " failed");
    return status;
  }
  hid_t check(hid_t id, const std::string& what) const {
    if (id < 0) fail(what + " failed");
    return id;
  }

 private:
  std::string path_;
};

// Owns one HDF5 identifier.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, kInvalidId)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, kInvalidId);
      closer_ = o.closer_;
    }
    return *this;
  }
  ~Handle() { reset(); }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  // Closes the identifier; returns the closer's status (0 when there was nothing to close).
  herr_t reset() {
    herr_t status = 0;
    if (id_ >= 0 && closer_ != nullptr) status = closer_(id_);
    id_ = kInvalidId;
    return status;
  }

 private:
  hid_t id_ = kInvalidId;
  Closer closer_ = nullptr;
};

Handle own_group(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Gclose);
}
Handle own_dataset(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Dclose);
}
Handle own_space(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Sclose);
}
Handle own_type(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Tclose);
}
Handle own_plist(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Pclose);
}
Handle own_attr(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Aclose);
}

std::string shape_string(const std::vector<hsize_t>& dims) {
  std::ostringstream os;
  os << '(';
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i) os << ", ";
    os << dims[i];
  }
  if (dims.size() == 1) os << ',';
  os << ')';
  return os.str();
}

// ----- small writers ----------------------------------------------------------------------------

Handle vl_string_type(const Ctx& c) {
  Handle t = own_type(c, H5Tcopy(H5T_C_S1), "copying the string type");
  c.check(H5Tset_size(t.get(), H5T_VARIABLE), "making the string type variable-length");
  c.check(H5Tset_cset(t.get(), H5T_CSET_UTF8), "setting the string type to UTF-8");
  return t;
}

Handle make_group(const Ctx& c, hid_t loc, const std::string& name) {
  return own_group(c, H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   "creating group " + name);
}

// Opens attribute `name` on `loc` if it exists (its type and shape are taken as given), else
// creates it with `file_type` and `space`.
Handle open_or_create_attr(const Ctx& c, hid_t loc, const std::string& name, hid_t file_type,
                           hid_t space) {
  const htri_t exists = H5Aexists(loc, name.c_str());
  c.check(exists, "checking for attribute " + name);
  if (exists > 0) return own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  return own_attr(c, H5Acreate2(loc, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                  "creating attribute " + name);
}

void attr_string(const Ctx& c, hid_t loc, const std::string& name, const std::string& value) {
  Handle type = vl_string_type(c);
  Handle space = own_space(c, H5Screate(H5S_SCALAR), "creating a scalar dataspace");
  Handle attr = open_or_create_attr(c, loc, name, type.get(), space.get());
  const char* p = value.c_str();
  c.check(H5Awrite(attr.get(), type.get(), &p), "writing attribute " + name);
}

void attr_strings(const Ctx& c, hid_t loc, const std::string& name,
                  const std::vector<std::string>& values) {
  Handle type = vl_string_type(c);
  const hsize_t n = values.size();
  Handle space = own_space(c, H5Screate_simple(1, &n, nullptr), "creating a dataspace");
  Handle attr = open_or_create_attr(c, loc, name, type.get(), space.get());
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v.c_str());
  if (n > 0) c.check(H5Awrite(attr.get(), type.get(), ptrs.data()), "writing attribute " + name);
}

template <typename T>
void attr_numeric(const Ctx& c, hid_t loc, const std::string& name, hid_t file_type,
                  hid_t mem_type, const std::vector<T>& values, bool scalar) {
  const hsize_t n = values.size();
  Handle space = scalar ? own_space(c, H5Screate(H5S_SCALAR), "creating a scalar dataspace")
                        : own_space(c, H5Screate_simple(1, &n, nullptr), "creating a dataspace");
  Handle attr = open_or_create_attr(c, loc, name, file_type, space.get());
  c.check(H5Awrite(attr.get(), mem_type, values.data()), "writing attribute " + name);
}

void attr_double(const Ctx& c, hid_t loc, const std::string& name, double v) {
  attr_numeric(c, loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, std::vector<double>{v}, true);
}
void attr_int32(const Ctx& c, hid_t loc, const std::string& name, std::int32_t v) {
  attr_numeric(c, loc, name, H5T_STD_I32LE, H5T_NATIVE_INT32, std::vector<std::int32_t>{v}, true);
}
void attr_int64(const Ctx& c, hid_t loc, const std::string& name, std::int64_t v) {
  attr_numeric(c, loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, std::vector<std::int64_t>{v}, true);
}

void dataset_string(const Ctx& c, hid_t loc, const std::string& name, const std::string& value) {
  Handle type = vl_string_type(c);
  Handle space = own_space(c, H5Screate(H5S_SCALAR), "creating a scalar dataspace");
  Handle ds = own_dataset(c, H5Dcreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT,
                                        H5P_DEFAULT, H5P_DEFAULT),
                          "creating dataset " + name);
  const char* p = value.c_str();
  c.check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "writing dataset " + name);
}

void dataset_strings(const Ctx& c, hid_t loc, const std::string& name,
                     const std::vector<std::string>& values) {
  Handle type = vl_string_type(c);
  const hsize_t n = values.size();
  Handle space = own_space(c, H5Screate_simple(1, &n, nullptr), "creating a dataspace");
  Handle ds = own_dataset(c, H5Dcreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT,
                                        H5P_DEFAULT, H5P_DEFAULT),
                          "creating dataset " + name);
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v.c_str());
  if (n > 0) {
    c.check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()),
            "writing dataset " + name);
  }
}

// A fixed-size, contiguous double dataset (possibly with a zero dimension); returns it so the
// caller can add attributes.
Handle dataset_doubles(const Ctx& c, hid_t loc, const std::string& name,
                       const std::vector<hsize_t>& dims, const double* data) {
  Handle space = own_space(c, H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                           "creating the dataspace of " + name);
  Handle ds = own_dataset(c, H5Dcreate2(loc, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT,
                                        H5P_DEFAULT, H5P_DEFAULT),
                          "creating dataset " + name);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total > 0 && data != nullptr) {  // null: written later (checkpoint slots)
    c.check(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data),
            "writing dataset " + name);
  }
  return ds;
}

// ----- small readers ----------------------------------------------------------------------------

std::string read_attr_string(const Ctx& c, hid_t loc, const std::string& name) {
  Handle attr = own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  Handle type = vl_string_type(c);
  char* p = nullptr;
  c.check(H5Aread(attr.get(), type.get(), &p), "reading attribute " + name);
  std::string out = p ? p : "";
  H5free_memory(p);
  return out;
}

std::vector<std::string> read_attr_strings(const Ctx& c, hid_t loc, const std::string& name) {
  Handle attr = own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  Handle space = own_space(c, H5Aget_space(attr.get()), "getting the dataspace of attribute " + name);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  c.check(static_cast<herr_t>(n < 0 ? -1 : 0), "sizing attribute " + name);
  std::vector<char*> ptrs(static_cast<std::size_t>(n), nullptr);
  Handle type = vl_string_type(c);
  if (n > 0) c.check(H5Aread(attr.get(), type.get(), ptrs.data()), "reading attribute " + name);
  std::vector<std::string> out;
  for (char* p : ptrs) {
    out.emplace_back(p ? p : "");
    H5free_memory(p);
  }
  return out;
}

std::int64_t read_attr_int64(const Ctx& c, hid_t loc, const std::string& name) {
  Handle attr = own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  std::int64_t v = 0;
  c.check(H5Aread(attr.get(), H5T_NATIVE_INT64, &v), "reading attribute " + name);
  return v;
}

std::string read_dataset_string(const Ctx& c, hid_t loc, const std::string& name) {
  Handle ds = own_dataset(c, H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "opening dataset " + name);
  Handle type = vl_string_type(c);
  char* p = nullptr;
  c.check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "reading dataset " + name);
  std::string out = p ? p : "";
  H5free_memory(p);
  return out;
}

// An attribute whose shape may change between writes (a growing list): deleted, then written.
void replace_attr_strings(const Ctx& c, hid_t loc, const std::string& name, const std::vector<std::string>& values) {
  const htri_t exists = H5Aexists(loc, name.c_str());
  c.check(exists, "checking for attribute " + name);
  if (exists > 0) c.check(H5Adelete(loc, name.c_str()), "deleting attribute " + name);
  attr_strings(c, loc, name, values);
}

// FNV-1a over a checkpoint's content: a slot half overwritten when a run was killed fails it.
class Checksum {
 public:
  void add(const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) hash_ = (hash_ ^ p[i]) * 1099511628211ULL;
  }
  void add(const std::string& text) { add(text.data(), text.size() + 1); }
  std::int64_t value() const { return static_cast<std::int64_t>(hash_); }

 private:
  std::uint64_t hash_ = 14695981039346656037ULL;
};

// Adds an array's values as the doubles the file stores; int32 and interleaved values are
// gathered a block at a time, so the sum equals the one over the doubles read back and needs no
// copy of the array.
void add_values(Checksum& sum, const NamedArray& a) {
  if (a.is_contiguous()) {
    sum.add(a.data().data(), a.data().size() * sizeof(double));
    return;
  }
  std::array<double, 4096> block;
  for (std::size_t first = 0; first < a.size(); first += block.size()) {
    const std::size_t count = std::min(block.size(), a.size() - first);
    a.copy_out(first, count, block.data());
    sum.add(block.data(), count * sizeof(double));
  }
}

// A checkpoint's checksum in three parts, in this order: the step, each array (name, values),
// the scalars and warnings. A reader can then add the arrays one at a time as it reads them.
void add_step(Checksum& sum, long step) {
  const std::int64_t value = step;
  sum.add(&value, sizeof value);
}
void add_array(Checksum& sum, const NamedArray& a) {
  sum.add(a.name);
  add_values(sum, a);
}
void add_scalars_and_warnings(Checksum& sum, const CheckpointRecord& r) {
  for (const auto& [name, v] : r.scalars) {
    sum.add(name);
    sum.add(&v, sizeof v);
  }
  for (const std::string& w : r.warnings) sum.add(w);
}

std::int64_t checksum_of(const CheckpointRecord& r) {
  Checksum sum;
  add_step(sum, r.step);
  for (const NamedArray& a : r.arrays) add_array(sum, a);
  add_scalars_and_warnings(sum, r);
  return sum.value();
}

// ----- extendible time series -------------------------------------------------------------------

// One dataset of shape (frames, inner...) growing by one frame per append.
class Series {
 public:
  Series() = default;
  // `inner` are the per-frame dimensions ({} for a scalar per frame).
  Series(const Ctx& c, hid_t loc, const std::string& name, hid_t file_type, hid_t mem_type,
         std::vector<hsize_t> inner, bool compress)
      : name_(name), mem_type_(mem_type) {
    dims_.push_back(0);
    dims_.insert(dims_.end(), inner.begin(), inner.end());
    const int rank = static_cast<int>(dims_.size());

    std::vector<hsize_t> maxdims = dims_;
    maxdims[0] = H5S_UNLIMITED;
    // A zero-length inner dimension cannot hold a chunk of length >= 1: let it be unlimited.
    for (std::size_t i = 1; i < maxdims.size(); ++i) {
      if (maxdims[i] == 0) maxdims[i] = H5S_UNLIMITED;
    }
    Handle space = own_space(c, H5Screate_simple(rank, dims_.data(), maxdims.data()),
                             "creating the dataspace of " + name);

    const hsize_t elem = H5Tget_size(file_type);
    if (elem == 0) c.fail("getting the element size for " + name + " failed");
    const std::vector<hsize_t> chunk = chunk_shape(inner, elem, compress);

    Handle dcpl = own_plist(c, H5Pcreate(H5P_DATASET_CREATE), "creating a dataset property list");
    c.check(H5Pset_chunk(dcpl.get(), rank, chunk.data()), "setting the chunk shape of " + name);
    if (compress) {
      c.check(H5Pset_shuffle(dcpl.get()), "enabling shuffle for " + name);
      c.check(H5Pset_deflate(dcpl.get(), 1), "enabling deflate for " + name);
    }
    // Room for a few chunks of this dataset, so a partly filled chunk stays cached between
    // appends instead of being recompressed and rewritten each frame.
    Handle dapl = own_plist(c, H5Pcreate(H5P_DATASET_ACCESS), "creating a dataset access property list");
    c.check(H5Pset_chunk_cache(dapl.get(), 1009, 4 * 1024 * 1024, 1.0), "setting the chunk cache of " + name);

    ds_ = own_dataset(c, H5Dcreate2(loc, name.c_str(), file_type, space.get(), H5P_DEFAULT,
                                    dcpl.get(), dapl.get()),
                      "creating dataset " + name);
  }

  // Opens an existing series (a run being resumed); its chunking and filters stay as created.
  static Series open(const Ctx& c, hid_t loc, const std::string& name, hid_t mem_type) {
    Series s;
    s.name_ = name;
    s.mem_type_ = mem_type;
    Handle dapl = own_plist(c, H5Pcreate(H5P_DATASET_ACCESS), "creating a dataset access property list");
    c.check(H5Pset_chunk_cache(dapl.get(), 1009, 4 * 1024 * 1024, 1.0), "setting the chunk cache of " + name);
    s.ds_ = own_dataset(c, H5Dopen2(loc, name.c_str(), dapl.get()), "opening dataset " + name);
    Handle space = own_space(c, H5Dget_space(s.ds_.get()), "getting the dataspace of " + name);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    c.check(rank, "getting the rank of " + name);
    if (rank < 1) c.fail("dataset " + name + " is not a time series");
    s.dims_.resize(static_cast<std::size_t>(rank));
    c.check(H5Sget_simple_extent_dims(space.get(), s.dims_.data(), nullptr), "getting the shape of " + name);
    return s;
  }

  // Drops every frame from index `frames` on (frames written after the checkpoint resumed from).
  void truncate(const Ctx& c, hsize_t frames) {
    if (frames >= dims_[0]) return;
    std::vector<hsize_t> shrunk = dims_;
    shrunk[0] = frames;
    c.check(H5Dset_extent(ds_.get(), shrunk.data()), "truncating dataset " + name_);
    dims_ = shrunk;
  }
  hsize_t frames() const { return dims_.empty() ? 0 : dims_[0]; }
  std::size_t inner_size(std::size_t k) const { return k + 1 < dims_.size() ? dims_[k + 1] : 0; }

  // Extends by one frame and writes `data` (product of inner dims elements of mem_type).
  void append(const Ctx& c, const void* data) { append_rows(c, data, 1); }

  // Extends by `rows` frames at once (a ragged record of a 1-D series).
  void append_rows(const Ctx& c, const void* data, hsize_t rows) {
    if (rows == 0) return;
    std::vector<hsize_t> grown = dims_;
    grown[0] += rows;
    c.check(H5Dset_extent(ds_.get(), grown.data()), "extending dataset " + name_);
    dims_ = grown;

    const int rank = static_cast<int>(dims_.size());
    std::vector<hsize_t> start(dims_.size(), 0);
    start[0] = dims_[0] - rows;
    std::vector<hsize_t> count = dims_;
    count[0] = rows;
    hsize_t total = 1;
    for (hsize_t d : count) total *= d;
    if (total == 0) return;

    Handle fspace = own_space(c, H5Dget_space(ds_.get()), "getting the dataspace of " + name_);
    c.check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
            "selecting the new frame of " + name_);
    Handle mspace = own_space(c, H5Screate_simple(rank, count.data(), nullptr),
                              "creating the memory dataspace for " + name_);
    c.check(H5Dwrite(ds_.get(), mem_type_, mspace.get(), fspace.get(), H5P_DEFAULT, data),
            "writing frame " + std::to_string(dims_[0] - 1) + " of " + name_);
  }

  hid_t id() const { return ds_.get(); }
  hsize_t rows() const { return dims_.empty() ? 0 : dims_[0]; }
  herr_t close() { return ds_.reset(); }

 private:
  static std::vector<hsize_t> chunk_shape(const std::vector<hsize_t>& inner, hsize_t elem, bool compress) {
    std::vector<hsize_t> chunk;
    chunk.push_back(kMaxChunkFrames);
    for (hsize_t d : inner) chunk.push_back(std::max<hsize_t>(d, 1));
    if (!compress) return chunk;  // step/time and energies: 1024 frames of one value each
    // Compressed chunks hold exactly one frame, so each is written once, whole, and never
    // rewritten. A chunk filled frame by frame would be recompressed into new file space at every
    // flush, and after a SIGKILL the last flushed index could point at space reused since
    // (measured: 3 unreadable files in 40 kills with multi-frame chunks, none with these).
    chunk[0] = 1;
    hsize_t frame_bytes = elem;
    for (std::size_t i = 1; i < chunk.size(); ++i) frame_bytes *= chunk[i];
    if (frame_bytes > kTargetChunkBytes) {  // large N: split the frame along the disc dimension
      hsize_t row_bytes = elem;
      for (std::size_t i = 2; i < chunk.size(); ++i) row_bytes *= chunk[i];
      chunk[1] = std::clamp<hsize_t>(kTargetChunkBytes / row_bytes, 1, chunk[1]);
    }
    return chunk;
  }

  std::string name_;
  hid_t mem_type_ = kInvalidId;
  std::vector<hsize_t> dims_;
  Handle ds_;
};

struct EnergySpec {
  const char* name;
  const char* description;
};

constexpr std::array<EnergySpec, 7> kEnergies = {{
    {"kinetic_translational", "translational kinetic energy, sum of m |v|^2 / 2 over the flowing discs"},
    {"kinetic_rotational", "rotational kinetic energy, sum of I omega^2 / 2 over the flowing discs"},
    {"elastic", "elastic energy stored in the current contact deformations"},
    {"potential_gravity",
     "gravitational potential energy, -sum m g.r over the flowing discs on unwrapped positions"},
    {"dissipated_normal", "cumulative energy dissipated by normal damping since t=0"},
    {"dissipated_tangential", "cumulative energy dissipated by tangential friction since t=0"},
    {"total", "sum of the six other energy series; constant up to integration error"},
}};

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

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

    Handle fapl = own_plist(ctx_, H5Pcreate(H5P_FILE_ACCESS), "creating the file access property list");
    const unsigned flags = overwrite ? H5F_ACC_TRUNC : H5F_ACC_EXCL;
    file_ = Handle(H5Fcreate(path.c_str(), flags, H5P_DEFAULT, fapl.get()), H5Fclose);
    if (!file_.valid()) ctx_.fail("cannot create the output file");
    try {
      write_header(meta, fixed);
      flush();
    } catch (...) {
      close_all_noexcept();
      std::error_code ec;
      std::filesystem::remove(path, ec);  // a half-written file would only mislead
      throw;
    }
  }

  // Reopens an interrupted run's file (RunWriter::reopen).
  Hdf5RunWriter(const std::string& path, std::size_t energy_rows, std::size_t frame_rows, int kept_slot)
      : ctx_(path), next_slot_(kept_slot == 0 ? 1 : 0) {
    file_ = Handle(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    if (!file_.valid())
      ctx_.fail("cannot open it for writing (is another chute-sim still writing it? After a crash "
                "that left HDF5's status flag set, `h5clear -s " + path + "` clears it)");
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
      run_status_ = own_group(ctx_, H5Gopen2(f, "/parameters/run_status", H5P_DEFAULT), "opening /parameters/run_status");
      attr_string(ctx_, run_status_.get(), "status", "running");
      flush();
    } catch (...) {
      close_all_noexcept();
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

  void write_run_status(const std::string& status, long last_step, const std::string& message) override {
    require_open("write_run_status");
    attr_string(ctx_, run_status_.get(), "status", status);
    attr_int64(ctx_, run_status_.get(), "last_step", last_step);
    attr_string(ctx_, run_status_.get(), "message", message);
    flush();
  }

  void write_last_good(const FrameView& f) override {
    require_open("write_last_good");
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
    attr_string(ctx_, g.get(), "guard", r.guard);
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

  void begin_profiles(const ProfileHeader& h) override {
    require_open("begin_profiles");
    const Ctx& c = ctx_;
    Handle obs = own_group(c, H5Gopen2(file_.get(), "/observables", H5P_DEFAULT), "opening /observables");
    Handle g = make_group(c, obs.get(), "profiles");
    attr_string(c, g.get(), "description",
                "height-binned profiles: bins [edge_k, edge_k+1) of height above the bed's centre line y = 0; "
                "each record averages `average_frames` frames sampled every `interval_steps` steps; an incomplete last window is not written");
    attr_string(c, g.get(), "height_origin", "bed centre line y = 0");
    attr_int64(c, g.get(), "interval_steps", h.interval);
    attr_int64(c, g.get(), "average_frames", h.average);
    const hsize_t bins = h.bin_edges.empty() ? 0 : h.bin_edges.size() - 1;
    Handle edges = dataset_doubles(c, g.get(), "bin_edges", {h.bin_edges.size()}, h.bin_edges.data());
    attr_string(c, edges.get(), "unit", "m");
    profile_step_ = Series(c, g.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    attr_string(c, profile_step_.id(), "description", "last sampled step of the window");
    profile_time_ = Series(c, g.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, false);
    attr_string(c, profile_time_.id(), "unit", "s");
    attr_string(c, profile_time_.id(), "description", "midpoint of the averaging window");
    profile_window_start_ = Series(c, g.get(), "window_start", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, false);
    attr_string(c, profile_window_start_.id(), "unit", "s");
    profile_window_end_ = Series(c, g.get(), "window_end", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, false);
    attr_string(c, profile_window_end_.id(), "unit", "s");
    profile_samples_ = Series(c, g.get(), "samples", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    attr_string(c, profile_samples_.id(), "description", "frames averaged in the record");
    profile_above_ = Series(c, g.get(), "above_top", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    attr_string(c, profile_above_.id(), "description", "disc centres above the last bin, summed over the samples");
    struct BinSpec {
      const char* name;
      const char* unit;
      const char* description;
    };
    const BinSpec specs[] = {
        {"area_fraction", "1", "fraction of the slab area L w covered by discs (exact disc-slab intersection)"},
        {"number_density", "1/m^2", "disc centres per unit area: mean count / (L w)"},
        {"mean_count", "1", "disc centres in the bin per frame"},
        {"velocity_x", "m/s", "mean velocity along the chute of the centres in the bin (negative: downhill)"},
        {"velocity_y", "m/s", "mean velocity normal to the chute of the centres in the bin"},
        {"temperature", "m^2/s^2",
         "granular temperature per unit mass, (var v_x + var v_y)/2 over the centres pooled over the window"},
        {"cluster_density", "1", "fraction of the bin's centres that belong to a cluster (paper section 3.2)"},
    };
    profile_bins_.clear();
    for (const BinSpec& b : specs) {
      if (std::string(b.name) == "cluster_density" && !h.has_cluster_density) continue;
      Series series(c, g.get(), b.name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {bins}, false);
      attr_string(c, series.id(), "unit", b.unit);
      attr_string(c, series.id(), "description", b.description);
      attr_string(c, series.id(), "empty_bins", "NaN where no centre fell in the bin (for centre-based means)");
      profile_bins_.emplace_back(b.name, std::move(series));
    }
  }

  void append_profile(const ProfileRecord& r) override {
    require_open("append_profile");
    const std::int64_t step = r.step, samples = r.samples, above = r.above_top;
    profile_step_.append(ctx_, &step);
    profile_time_.append(ctx_, &r.time);
    profile_window_start_.append(ctx_, &r.window_start);
    profile_window_end_.append(ctx_, &r.window_end);
    profile_samples_.append(ctx_, &samples);
    profile_above_.append(ctx_, &above);
    for (auto& [name, series] : profile_bins_) {
      const std::vector<double>& v = name == "area_fraction"     ? r.area_fraction
                                     : name == "number_density"  ? r.number_density
                                     : name == "mean_count"      ? r.mean_count
                                     : name == "velocity_x"      ? r.velocity_x
                                     : name == "velocity_y"      ? r.velocity_y
                                     : name == "temperature"     ? r.temperature
                                                                 : r.cluster_density;
      series.append(ctx_, v.data());
    }
  }

  void begin_clusters(const ClusterHeader& h) override {
    require_open("begin_clusters");
    const Ctx& c = ctx_;
    Handle obs = own_group(c, H5Gopen2(file_.get(), "/observables", H5P_DEFAULT), "opening /observables");
    Handle g = make_group(c, obs.get(), "clusters");
    attr_string(c, g.get(), "description",
                "paper section 3.2: two discs are linked while their centres have stayed within lambda (r_i + r_j)/2 "
                "(lambda R for equal discs) for at least min_steps consecutive steps; clusters are the connected "
                "components of two or more linked discs");
    attr_double(c, g.get(), "lambda", h.lambda);
    attr_int64(c, g.get(), "min_steps", h.min_steps);
    attr_int64(c, g.get(), "check_interval_steps", h.check_interval);
    attr_int64(c, g.get(), "interval_steps", h.interval);
    cluster_step_ = Series(c, g.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    cluster_time_ = Series(c, g.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, false);
    attr_string(c, cluster_time_.id(), "unit", "s");
    cluster_count_ = Series(c, g.get(), "cluster_count", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    cluster_largest_ = Series(c, g.get(), "largest", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    attr_string(c, cluster_largest_.id(), "description", "discs in the largest cluster (0: none)");
    cluster_members_ = Series(c, g.get(), "members", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    attr_string(c, cluster_members_.id(), "description", "discs that belong to a cluster");
    cluster_id_ = Series(c, g.get(), "cluster_id", H5T_STD_I32LE, H5T_NATIVE_INT32, {n_}, true);
    attr_string(c, cluster_id_.id(), "description", "per frame and disc: index of its cluster, -1 for none");
    cluster_sizes_ = Series(c, g.get(), "sizes", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
    attr_string(c, cluster_sizes_.id(), "description",
                "all frames' cluster sizes, concatenated: frame f holds sizes[sizes_offset[f] : sizes_offset[f] + "
                "cluster_count[f]], size of cluster k at index k");
    cluster_sizes_offset_ = Series(c, g.get(), "sizes_offset", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, false);
  }

  void append_clusters(const ClusterFrame& f) override {
    require_open("append_clusters");
    if (n_ > 0 && f.cluster_id == nullptr) throw std::invalid_argument("append_clusters: null cluster_id");
    const std::int64_t step = f.step, count = static_cast<std::int64_t>(f.sizes.size());
    std::int64_t largest = 0, members = 0;
    for (std::int64_t size : f.sizes) largest = std::max(largest, size), members += size;
    const auto offset = static_cast<std::int64_t>(cluster_sizes_.rows());
    cluster_step_.append(ctx_, &step);
    cluster_time_.append(ctx_, &f.time);
    cluster_count_.append(ctx_, &count);
    cluster_largest_.append(ctx_, &largest);
    cluster_members_.append(ctx_, &members);
    cluster_id_.append(ctx_, f.cluster_id);
    cluster_sizes_offset_.append(ctx_, &offset);
    cluster_sizes_.append_rows(ctx_, f.sizes.data(), f.sizes.size());
  }

  void write_regime(const RegimeRecord& r) override {
    require_open("write_regime");
    const Ctx& c = ctx_;
    Handle obs = own_group(c, H5Gopen2(file_.get(), "/observables", H5P_DEFAULT), "opening /observables");
    const htri_t exists = H5Lexists(obs.get(), "regime", H5P_DEFAULT);
    Handle g = exists > 0 ? own_group(c, H5Gopen2(obs.get(), "regime", H5P_DEFAULT), "opening regime")
                          : make_group(c, obs.get(), "regime");
    attr_string(c, g.get(), "description",
                "markers on the kinetic energy series (translational + rotational): the kink of the smooth-bed curve "
                "(paper fig. 3; best two-line fit against the best parabola) and saturation into a steady state "
                "(paper fig. 17; relative change of the mean over two consecutive windows)");
    attr_int32(c, g.get(), "kink_searched", r.kink_searched ? 1 : 0);
    attr_int32(c, g.get(), "kink_detected", r.kink_detected ? 1 : 0);
    attr_int64(c, g.get(), "kink_step", r.kink_step);
    attr_double(c, g.get(), "kink_time_s", r.kink_time);
    attr_double(c, g.get(), "slope_before_J_per_s", r.slope_before);
    attr_double(c, g.get(), "slope_after_J_per_s", r.slope_after);
    attr_double(c, g.get(), "kink_sharpness", r.sharpness);
    attr_double(c, g.get(), "kink_after_time_s", r.kink_after_time);
    attr_double(c, g.get(), "kink_min_slope_ratio", r.kink_min_slope_ratio);
    attr_double(c, g.get(), "kink_min_sharpness", r.kink_min_sharpness);
    attr_int32(c, g.get(), "steady_searched", r.steady_searched ? 1 : 0);
    attr_int32(c, g.get(), "steady_reached", r.steady_reached ? 1 : 0);
    attr_int64(c, g.get(), "steady_step", r.steady_step);
    attr_double(c, g.get(), "steady_time_s", r.steady_time);
    attr_double(c, g.get(), "steady_tolerance", r.steady_tolerance);
    attr_double(c, g.get(), "steady_window_s", r.steady_window);
    attr_double(c, g.get(), "steady_last_change", r.last_change);
  }

  void write_checkpoint(const CheckpointRecord& r) override {
    require_open("write_checkpoint");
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
    if (r.warnings != written_warnings_[next_slot_]) {  // rarely changes: no heap churn per flush
      replace_attr_strings(c, slot.get(), "warnings", r.warnings);
      written_warnings_[next_slot_] = r.warnings;
    }
    attr_int64(c, slot.get(), "checksum", checksum_of(r));
    attr_int64(c, slot.get(), "step", r.step);
    next_slot_ = 1 - next_slot_;
    flush();
  }

  void flush() override {
    require_open("flush");
    ctx_.check(H5Fflush(file_.get(), H5F_SCOPE_GLOBAL), "flushing");
  }

  void close() override {
    if (!file_.valid()) return;
    bool ok = close_objects();
    ok = (file_.reset() >= 0) && ok;
    if (!ok) ctx_.fail("closing the file failed");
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
    for (Series* s : {&profile_step_, &profile_time_, &profile_window_start_, &profile_window_end_, &profile_samples_,
                      &profile_above_, &cluster_step_, &cluster_time_, &cluster_count_, &cluster_largest_,
                      &cluster_members_, &cluster_id_, &cluster_sizes_, &cluster_sizes_offset_})
      done(s->close());
    for (auto& named : profile_bins_) done(named.second.close());
    done(run_status_.reset());
    for (Handle* h : {&last_good_.step, &last_good_.time}) done(h->reset());
    for (Handle& h : last_good_.arrays) done(h.reset());
    done(last_good_.group.reset());
    return ok;
  }

  void close_all_noexcept() noexcept {
    close_objects();
    file_.reset();
    H5Eclear2(H5E_DEFAULT);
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
      attr_double(c, p.get(), "dt_s", meta.dt);
      attr_double(c, p.get(), "chute_length_m", meta.chute_length);
      attr_double(c, p.get(), "angle_deg", meta.angle_deg);
      attr_double(c, p.get(), "gravity_m_s2", meta.gravity);
      dataset_string(c, p.get(), "scene_yaml", meta.scene_yaml_verbatim);
      dataset_string(c, p.get(), "scene_resolved_yaml", meta.scene_yaml_resolved);
      dataset_strings(c, p.get(), "overrides", meta.overrides);
      run_status_ = make_group(c, p.get(), "run_status");
      attr_string(c, run_status_.get(), "status", "running");
      attr_int64(c, run_status_.get(), "last_step", 0);
      attr_string(c, run_status_.get(), "message", "");
    }
  }

  Ctx ctx_;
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
  Series profile_step_, profile_time_, profile_window_start_, profile_window_end_, profile_samples_, profile_above_;
  std::vector<std::pair<std::string, Series>> profile_bins_;
  Series cluster_step_, cluster_time_, cluster_count_, cluster_largest_, cluster_members_, cluster_id_, cluster_sizes_,
      cluster_sizes_offset_;
  Handle run_status_;
  std::vector<double> pair_;
  std::vector<std::int32_t> image_;
};

// ----- reading ----------------------------------------------------------------------------------

// True if every component of the absolute `path` exists as a link (and resolves to an object).
bool object_exists(const Ctx& c, hid_t file, const std::string& path) {
  std::string prefix;
  std::size_t pos = 1;
  while (pos <= path.size()) {
    std::size_t next = path.find('/', pos);
    if (next == std::string::npos) next = path.size();
    prefix = path.substr(0, next);
    const htri_t link = H5Lexists(file, prefix.c_str(), H5P_DEFAULT);
    c.check(link, "checking for " + prefix);
    if (link == 0) return false;
    const htri_t obj = H5Oexists_by_name(file, prefix.c_str(), H5P_DEFAULT);
    c.check(obj, "checking for " + prefix);
    if (obj == 0) return false;
    pos = next + 1;
  }
  return true;
}

struct OpenDataset {
  Handle ds;
  std::vector<hsize_t> dims;
};

OpenDataset open_numeric(const Ctx& c, hid_t file, const std::string& name) {
  {
    Handle obj(c.check(H5Oopen(file, name.c_str(), H5P_DEFAULT), "opening " + name), H5Oclose);
    if (H5Iget_type(obj.get()) != H5I_DATASET) c.fail(name + " is not a dataset");
  }
  OpenDataset out;
  out.ds = own_dataset(c, H5Dopen2(file, name.c_str(), H5P_DEFAULT), "opening dataset " + name);
  Handle type = own_type(c, H5Dget_type(out.ds.get()), "getting the type of " + name);
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) c.fail("dataset " + name + " is not numeric");
  Handle space = own_space(c, H5Dget_space(out.ds.get()), "getting the dataspace of " + name);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  c.check(rank, "getting the rank of " + name);
  out.dims.resize(static_cast<std::size_t>(rank));
  if (rank > 0) c.check(H5Sget_simple_extent_dims(space.get(), out.dims.data(), nullptr), "getting the shape of " + name);
  return out;
}

[[noreturn]] void bad_shape(const Ctx& c, const std::string& name, const std::vector<hsize_t>& found,
                            const std::string& expected) {
  c.fail("dataset " + name + " has shape " + shape_string(found) + ", expected " + expected);
}

// Reads the whole dataset (dims as checked by the caller) as doubles.
std::vector<double> read_all(const Ctx& c, const OpenDataset& d, const std::string& name) {
  hsize_t total = 1;
  for (hsize_t x : d.dims) total *= x;
  std::vector<double> out(total);
  if (total > 0) {
    c.check(H5Dread(d.ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), "reading " + name);
  }
  return out;
}

// Reads the last frame (index dims[0]-1) of a (frames, ...) dataset as doubles.
std::vector<double> read_last_frame(const Ctx& c, const OpenDataset& d, const std::string& name) {
  std::vector<hsize_t> start(d.dims.size(), 0);
  start[0] = d.dims[0] - 1;
  std::vector<hsize_t> count = d.dims;
  count[0] = 1;
  hsize_t total = 1;
  for (hsize_t x : count) total *= x;
  std::vector<double> out(total);
  if (total == 0) return out;
  Handle fspace = own_space(c, H5Dget_space(d.ds.get()), "getting the dataspace of " + name);
  c.check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
          "selecting the last frame of " + name);
  Handle mspace = own_space(c, H5Screate_simple(1, &total, nullptr), "creating a memory dataspace");
  c.check(H5Dread(d.ds.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, out.data()),
          "reading the last frame of " + name);
  return out;
}

// Reads the pairs of a dataset of shape (N, 2), or of frame `frame` of one of shape
// (frames, N, 2), into two columns a block of rows at a time: the interleaved pairs are never
// held whole (16 B per disc more while a start file of 10^6 discs is read).
void read_pair_columns(const Ctx& c, const OpenDataset& d, const std::string& name, hsize_t frame,
                       std::vector<double>& a, std::vector<double>& b) {
  const bool framed = d.dims.size() == 3;
  const hsize_t n = d.dims[framed ? 1 : 0];
  a.resize(n);
  b.resize(n);
  constexpr hsize_t kBlockRows = kTargetChunkBytes / (2 * sizeof(double));  // one trajectory chunk
  std::vector<double> block(2 * std::min(n, kBlockRows));
  Handle fspace = own_space(c, H5Dget_space(d.ds.get()), "getting the dataspace of " + name);
  for (hsize_t first = 0; first < n; first += kBlockRows) {
    const hsize_t rows = std::min(kBlockRows, n - first), values = 2 * rows;
    const std::vector<hsize_t> start = framed ? std::vector<hsize_t>{frame, first, 0} : std::vector<hsize_t>{first, 0};
    const std::vector<hsize_t> count = framed ? std::vector<hsize_t>{1, rows, 2} : std::vector<hsize_t>{rows, 2};
    c.check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
            "selecting rows of " + name);
    Handle mspace = own_space(c, H5Screate_simple(1, &values, nullptr), "creating a memory dataspace");
    c.check(H5Dread(d.ds.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, block.data()),
            "reading " + name);
    for (hsize_t i = 0; i < rows; ++i) {
      a[first + i] = block[2 * i];
      b[first + i] = block[2 * i + 1];
    }
  }
}

std::vector<double> read_vector(const Ctx& c, hid_t file, const std::string& name, hsize_t n) {
  if (!object_exists(c, file, name)) c.fail("dataset " + name + " is missing (expected shape (" + std::to_string(n) + ",))");
  OpenDataset d = open_numeric(c, file, name);
  if (d.dims.size() != 1 || d.dims[0] != n) bad_shape(c, name, d.dims, "(" + std::to_string(n) + ",)");
  return read_all(c, d, name);
}

DiscTable read_chute_output(const Ctx& c, hid_t file) {
  DiscTable t;
  const std::string pos_name = "/particles/flow/position/value";
  OpenDataset pos = open_numeric(c, file, pos_name);
  if (pos.dims.size() != 3 || pos.dims[2] != 2 || pos.dims[0] == 0) {
    if (pos.dims.size() == 3 && pos.dims[0] == 0) c.fail(pos_name + " has no frames (shape " + shape_string(pos.dims) + ")");
    bad_shape(c, pos_name, pos.dims, "(frames >= 1, N, 2)");
  }
  const hsize_t n = pos.dims[1];
  const std::string ns = std::to_string(n);
  read_pair_columns(c, pos, pos_name, pos.dims[0] - 1, t.x, t.y);

  const std::string vel_name = "/particles/flow/velocity/value";
  if (object_exists(c, file, vel_name)) {
    OpenDataset vel = open_numeric(c, file, vel_name);
    if (vel.dims.size() != 3 || vel.dims[0] == 0 || vel.dims[1] != n || vel.dims[2] != 2) {
      bad_shape(c, vel_name, vel.dims, "(frames >= 1, " + ns + ", 2)");
    }
    read_pair_columns(c, vel, vel_name, vel.dims[0] - 1, t.vx, t.vy);
  } else {
    t.vx.assign(n, 0.0);
    t.vy.assign(n, 0.0);
  }

  const std::string om_name = "/particles/flow/angular_velocity/value";
  if (object_exists(c, file, om_name)) {
    OpenDataset om = open_numeric(c, file, om_name);
    if (om.dims.size() != 2 || om.dims[0] == 0 || om.dims[1] != n) {
      bad_shape(c, om_name, om.dims, "(frames >= 1, " + ns + ")");
    }
    t.omega = read_last_frame(c, om, om_name);
  } else {
    t.omega.assign(n, 0.0);
  }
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

// Called before anything else touches HDF5. HDF5 1.10.8 crashes at process exit (SIGSEGV in
// H5_term_library -> H5F__close_cb) after an H5Fclose that failed, which is what a full disk or
// an exceeded file size limit produces: the failed close leaves the file's ID registered with a
// half-destroyed object, and the library's atexit clean-up closes it again. This file closes
// every object it opens itself, so that clean-up is not needed: it is turned off before the
// library initialises (tests/system/test_faults.cpp, the file size limit case).
void prepare_hdf5() {
  static const bool prepared = [] {
    H5dont_atexit();
    return true;
  }();
  (void)prepared;
}

}  // namespace

std::unique_ptr<RunWriter> RunWriter::create(const std::string& path, bool overwrite, const RunMetadata& meta,
                                             const StaticDataView& fixed) {
  prepare_hdf5();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::error_code ec;
  if (!overwrite && std::filesystem::exists(path, ec)) {
    throw IoError("output file " + path + " exists; pass --overwrite to replace it");
  }
  return std::make_unique<Hdf5RunWriter>(path, overwrite, meta, fixed);
}

std::unique_ptr<RunWriter> RunWriter::reopen(const std::string& path, std::size_t energy_rows, std::size_t frame_rows,
                                             int kept_slot) {
  prepare_hdf5();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  return std::make_unique<Hdf5RunWriter>(path, energy_rows, frame_rows, kept_slot);
}

namespace {

Handle open_for_reading(const Ctx& c, const std::string& path) {
  prepare_hdf5();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError("HDF5 file '" + path + "': " +
                  (std::filesystem::exists(path, ec) ? "is not a regular file" : "does not exist"));
  }
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 <= 0) {
    H5Eclear2(H5E_DEFAULT);
    throw IoError("HDF5 file '" + path + "': not an HDF5 file (or unreadable)");
  }
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid())
    c.fail("cannot open it for reading (after a crash that left HDF5's status flag set, `h5clear -s " + path +
           "` clears it)");
  return file;
}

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
  run.energy_steps = read_steps(c, f, std::string("/observables/energy/") + kEnergies[0].name + "/step");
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

DiscTable read_discs_hdf5(const std::string& path) {
  const Ctx c(path);
  const Handle file = open_for_reading(c, path);
  if (object_exists(c, file.get(), "/particles/flow/position/value")) return read_chute_output(c, file.get());
  return read_top_level(c, file.get());
}

}  // namespace chute
