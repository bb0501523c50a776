#pragma once
// The HDF5 handle toolkit of src/io: identifiers that close themselves, errors that name the
// file and HDF5's own reason, small typed writers and readers, and the extendible time series.
// Included only by src/io's .cpp files (tests/unit/layering.py keeps hdf5.h inside src/io).

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "core/errors.hpp"
#include "io/file_identity.hpp"
#include "io/layout.hpp"

namespace chute::h5 {

inline constexpr hid_t kInvalidId = -1;
inline constexpr hsize_t kTargetChunkBytes = layout::kTargetChunkBytes;
inline constexpr hsize_t kMaxChunkFrames = layout::kMaxChunkFrames;

// ----- error handling -------------------------------------------------------------------------

inline herr_t collect_innermost(unsigned n, const H5E_error2_t* err, void* client) {
  if (n == 0 && err != nullptr && err->desc != nullptr) {
    *static_cast<std::string*>(client) = err->desc;
  }
  return 0;
}

// The most specific message on HDF5's error stack (empty when there is none); clears the stack.
inline std::string hdf5_detail() {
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

inline Handle own_group(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Gclose);
}
inline Handle own_dataset(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Dclose);
}
inline Handle own_space(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Sclose);
}
inline Handle own_type(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Tclose);
}
inline Handle own_plist(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Pclose);
}
inline Handle own_attr(const Ctx& c, hid_t id, const std::string& what) {
  return Handle(c.check(id, what), H5Aclose);
}

inline std::string shape_string(const std::vector<hsize_t>& dims) {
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

inline Handle vl_string_type(const Ctx& c) {
  Handle t = own_type(c, H5Tcopy(H5T_C_S1), "copying the string type");
  c.check(H5Tset_size(t.get(), H5T_VARIABLE), "making the string type variable-length");
  c.check(H5Tset_cset(t.get(), H5T_CSET_UTF8), "setting the string type to UTF-8");
  return t;
}

inline Handle make_group(const Ctx& c, hid_t loc, const std::string& name) {
  return own_group(c, H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   "creating group " + name);
}

// Opens attribute `name` on `loc` if it exists (its type and shape are taken as given), else
// creates it with `file_type` and `space`.
inline Handle open_or_create_attr(const Ctx& c, hid_t loc, const std::string& name, hid_t file_type,
                           hid_t space) {
  const htri_t exists = H5Aexists(loc, name.c_str());
  c.check(exists, "checking for attribute " + name);
  if (exists > 0) return own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  return own_attr(c, H5Acreate2(loc, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                  "creating attribute " + name);
}

inline void attr_string(const Ctx& c, hid_t loc, const std::string& name, const std::string& value) {
  Handle type = vl_string_type(c);
  Handle space = own_space(c, H5Screate(H5S_SCALAR), "creating a scalar dataspace");
  Handle attr = open_or_create_attr(c, loc, name, type.get(), space.get());
  const char* p = value.c_str();
  c.check(H5Awrite(attr.get(), type.get(), &p), "writing attribute " + name);
}

inline void attr_strings(const Ctx& c, hid_t loc, const std::string& name,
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
inline void attr_numeric(const Ctx& c, hid_t loc, const std::string& name, hid_t file_type,
                  hid_t mem_type, const std::vector<T>& values, bool scalar) {
  const hsize_t n = values.size();
  Handle space = scalar ? own_space(c, H5Screate(H5S_SCALAR), "creating a scalar dataspace")
                        : own_space(c, H5Screate_simple(1, &n, nullptr), "creating a dataspace");
  Handle attr = open_or_create_attr(c, loc, name, file_type, space.get());
  c.check(H5Awrite(attr.get(), mem_type, values.data()), "writing attribute " + name);
}

inline void attr_double(const Ctx& c, hid_t loc, const std::string& name, double v) {
  attr_numeric(c, loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, std::vector<double>{v}, true);
}
inline void attr_int32(const Ctx& c, hid_t loc, const std::string& name, std::int32_t v) {
  attr_numeric(c, loc, name, H5T_STD_I32LE, H5T_NATIVE_INT32, std::vector<std::int32_t>{v}, true);
}
inline void attr_int64(const Ctx& c, hid_t loc, const std::string& name, std::int64_t v) {
  attr_numeric(c, loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, std::vector<std::int64_t>{v}, true);
}

inline void dataset_string(const Ctx& c, hid_t loc, const std::string& name, const std::string& value) {
  Handle type = vl_string_type(c);
  Handle space = own_space(c, H5Screate(H5S_SCALAR), "creating a scalar dataspace");
  Handle ds = own_dataset(c, H5Dcreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT,
                                        H5P_DEFAULT, H5P_DEFAULT),
                          "creating dataset " + name);
  const char* p = value.c_str();
  c.check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "writing dataset " + name);
}

inline void dataset_strings(const Ctx& c, hid_t loc, const std::string& name,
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
inline Handle dataset_doubles(const Ctx& c, hid_t loc, const std::string& name,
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

inline std::string read_attr_string(const Ctx& c, hid_t loc, const std::string& name) {
  Handle attr = own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  Handle type = vl_string_type(c);
  char* p = nullptr;
  c.check(H5Aread(attr.get(), type.get(), &p), "reading attribute " + name);
  std::string out = p ? p : "";
  H5free_memory(p);
  return out;
}

// A string attribute, or "" when the object has none (a file written before it was kept).
inline std::string read_attr_string_if_any(const Ctx& c, hid_t loc, const std::string& name) {
  const htri_t has = H5Aexists(loc, name.c_str());
  c.check(has, "checking for attribute " + name);
  return has > 0 ? read_attr_string(c, loc, name) : std::string();
}

// The id of the run that created the file (/parameters@run_id; "" in files older than it).
inline std::string stored_run_id(const Ctx& c, hid_t file) {
  Handle p = own_group(c, H5Gopen2(file, "/parameters", H5P_DEFAULT), "opening /parameters");
  return read_attr_string_if_any(c, p.get(), "run_id");
}

inline std::vector<std::string> read_attr_strings(const Ctx& c, hid_t loc, const std::string& name) {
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

inline std::int64_t read_attr_int64(const Ctx& c, hid_t loc, const std::string& name) {
  Handle attr = own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  std::int64_t v = 0;
  c.check(H5Aread(attr.get(), H5T_NATIVE_INT64, &v), "reading attribute " + name);
  return v;
}

inline std::string read_dataset_string(const Ctx& c, hid_t loc, const std::string& name) {
  Handle ds = own_dataset(c, H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "opening dataset " + name);
  Handle type = vl_string_type(c);
  char* p = nullptr;
  c.check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "reading dataset " + name);
  std::string out = p ? p : "";
  H5free_memory(p);
  return out;
}

// An attribute whose shape may change between writes (a growing list): deleted, then written.
inline void replace_attr_strings(const Ctx& c, hid_t loc, const std::string& name, const std::vector<std::string>& values) {
  const htri_t exists = H5Aexists(loc, name.c_str());
  c.check(exists, "checking for attribute " + name);
  if (exists > 0) c.check(H5Adelete(loc, name.c_str()), "deleting attribute " + name);
  attr_strings(c, loc, name, values);
}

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
    // Every chunk carries a Fletcher32 checksum, which HDF5 checks on every read: a damaged
    // chunk is an error with its frame, never wrong numbers (chute-sim verify, run --resume).
    c.check(H5Pset_fletcher32(dcpl.get()), "enabling the Fletcher32 checksum for " + name);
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
    // Uncompressed: 1024 rows (step/time and energies), fewer for wide rows (a profile of many
    // bins), so that a chunk, which HDF5 holds whole in memory, stays within the target size.
    if (!compress) {
      hsize_t record_bytes = elem;
      for (std::size_t i = 1; i < chunk.size(); ++i) record_bytes *= chunk[i];
      chunk[0] = std::clamp<hsize_t>(kTargetChunkBytes / record_bytes, 1, kMaxChunkFrames);
      return chunk;
    }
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

// ----- reading ----------------------------------------------------------------------------------

// True if every component of the absolute `path` exists as a link (and resolves to an object).
inline bool object_exists(const Ctx& c, hid_t file, const std::string& path) {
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

inline OpenDataset open_numeric(const Ctx& c, hid_t file, const std::string& name) {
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

[[noreturn]] inline void bad_shape(const Ctx& c, const std::string& name, const std::vector<hsize_t>& found,
                            const std::string& expected) {
  c.fail("dataset " + name + " has shape " + shape_string(found) + ", expected " + expected);
}

// Reads the whole dataset (dims as checked by the caller) as doubles.
inline std::vector<double> read_all(const Ctx& c, const OpenDataset& d, const std::string& name) {
  hsize_t total = 1;
  for (hsize_t x : d.dims) total *= x;
  std::vector<double> out(total);
  if (total > 0) {
    c.check(H5Dread(d.ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), "reading " + name);
  }
  return out;
}

// Reads frame `frame` of a (frames, ...) dataset as doubles.
inline std::vector<double> read_frame(const Ctx& c, const OpenDataset& d, const std::string& name, hsize_t frame) {
  std::vector<hsize_t> start(d.dims.size(), 0);
  start[0] = frame;
  std::vector<hsize_t> count = d.dims;
  count[0] = 1;
  hsize_t total = 1;
  for (hsize_t x : count) total *= x;
  std::vector<double> out(total);
  if (total == 0) return out;
  Handle fspace = own_space(c, H5Dget_space(d.ds.get()), "getting the dataspace of " + name);
  c.check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
          "selecting frame " + std::to_string(frame) + " of " + name);
  Handle mspace = own_space(c, H5Screate_simple(1, &total, nullptr), "creating a memory dataspace");
  c.check(H5Dread(d.ds.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, out.data()),
          "reading frame " + std::to_string(frame) + " of " + name);
  return out;
}

// Reads the pairs of a dataset of shape (N, 2), or of frame `frame` of one of shape
// (frames, N, 2), into two columns a block of rows at a time: the interleaved pairs are never
// held whole (16 B per disc more while a start file of 10^6 discs is read).
inline void read_pair_columns(const Ctx& c, const OpenDataset& d, const std::string& name, hsize_t frame,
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

inline std::vector<double> read_vector(const Ctx& c, hid_t file, const std::string& name, hsize_t n) {
  if (!object_exists(c, file, name)) c.fail("dataset " + name + " is missing (expected shape (" + std::to_string(n) + ",))");
  OpenDataset d = open_numeric(c, file, name);
  if (d.dims.size() != 1 || d.dims[0] != n) bad_shape(c, name, d.dims, "(" + std::to_string(n) + ",)");
  return read_all(c, d, name);
}

// The rows of dataset `d` (rows along its first dimension) that lie in storage HDF5 allocated:
// what a writer wrote. A chunked series whose extent was set past its data (a kill between the
// extent and the flush, or a file resized to claim rows it does not hold) reads zeros there
// without an error, and its extent can claim 10^9 rows; a reader bounds its work by this, not
// by the extent. The row blocks are visited from the first only until every allocated chunk is
// found, and no further than a few more blocks than the dataset has chunks, so the unwritten
// rows are never visited one by one.
inline hsize_t written_rows(const Ctx& c, const OpenDataset& d, const std::string& name) {
  if (d.dims.empty()) return 0;
  const hsize_t extent = d.dims[0];
  Handle dcpl = own_plist(c, H5Dget_create_plist(d.ds.get()), "getting the creation properties of " + name);
  if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED || extent == 0) return extent;
  const int rank = static_cast<int>(d.dims.size());
  std::vector<hsize_t> chunk(d.dims.size(), 1), offset(d.dims.size(), 0);
  c.check(H5Pget_chunk(dcpl.get(), rank, chunk.data()), "getting the chunk shape of " + name);
  Handle space = own_space(c, H5Dget_space(d.ds.get()), "getting the dataspace of " + name);
  hsize_t allocated = 0;
  c.check(H5Dget_num_chunks(d.ds.get(), space.get(), &allocated), "counting the written chunks of " + name);
  // The allocated chunks among those of the row block at offset[0].
  auto count_block = [&](auto&& self, std::size_t dim) -> hsize_t {
    if (dim == d.dims.size()) {
      hsize_t bytes = 0;
      const bool stored = H5Dget_chunk_storage_size(d.ds.get(), offset.data(), &bytes) >= 0 && bytes > 0;
      H5Eclear2(H5E_DEFAULT);
      return stored ? 1 : 0;
    }
    hsize_t found = 0;
    for (hsize_t o = 0; o < d.dims[dim]; o += chunk[dim]) offset[dim] = o, found += self(self, dim + 1);
    return found;
  };
  constexpr hsize_t kHoleAllowance = 1024;  // empty row blocks between written ones (damage)
  hsize_t found = 0, empty_blocks = 0, written = 0;
  for (hsize_t first = 0; first < extent && found < allocated && empty_blocks <= allocated + kHoleAllowance;
       first += chunk[0]) {
    offset[0] = first;
    const hsize_t in_block = count_block(count_block, 1);
    if (in_block == 0) {
      ++empty_blocks;
      continue;
    }
    found += in_block;
    written = std::min(extent, first + chunk[0]);
  }
  return written;
}

// The first `rows` rows of a one-dimensional dataset, as doubles.
inline std::vector<double> read_first_rows(const Ctx& c, const OpenDataset& d, const std::string& name, hsize_t rows) {
  std::vector<double> out(rows);
  if (rows == 0) return out;
  Handle fspace = own_space(c, H5Dget_space(d.ds.get()), "getting the dataspace of " + name);
  const hsize_t start = 0;
  c.check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, &start, nullptr, &rows, nullptr), "selecting rows of " + name);
  Handle mspace = own_space(c, H5Screate_simple(1, &rows, nullptr), "creating a memory dataspace");
  c.check(H5Dread(d.ds.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, out.data()), "reading " + name);
  return out;
}

// Called before anything else touches HDF5. HDF5 1.10.8 crashes at process exit (SIGSEGV in
// H5_term_library -> H5F__close_cb) after an H5Fclose that failed, which is what a full disk or
// an exceeded file size limit produces: the failed close leaves the file's ID registered with a
// half-destroyed object, and the library's atexit clean-up closes it again. This file closes
// every object it opens itself, so that clean-up is not needed: it is turned off before the
// library initialises (tests/system/test_faults.cpp, the file size limit case).
inline void prepare_hdf5() {
  static const bool prepared = [] {
    H5dont_atexit();
    return true;
  }();
  (void)prepared;
}

// Opens `path` read-only, saying plainly when it is missing, not a regular file or not HDF5.
inline Handle open_for_reading(const Ctx& c, const std::string& path) {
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
  if (!file.valid() && locked_by_another_writer(path))
    c.fail("is being written by another process (it holds the file's lock): wait until that run ends or stop it");
  if (!file.valid())
    c.fail("cannot open it for reading (after a crash that left HDF5's status flag set, `h5clear -s " + path +
           "` clears it)");
  return file;
}

}  // namespace chute::h5
