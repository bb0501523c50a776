#include "io/frame_export.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>

#include "io/file_identity.hpp"
#include "io/h5_toolkit.hpp"

namespace chute {
using namespace h5;
namespace {

constexpr const char* kPosition = "/particles/flow/position/value";
constexpr const char* kVelocity = "/particles/flow/velocity/value";
constexpr const char* kOmega = "/particles/flow/angular_velocity/value";
constexpr const char* kImage = "/particles/flow/image/value";
constexpr const char* kSteps = "/particles/flow/position/step";
constexpr const char* kTimes = "/particles/flow/position/time";
constexpr const char* kClusterIds = "/observables/clusters/cluster_id";
constexpr const char* kClusterSteps = "/observables/clusters/step";

[[noreturn]] void not_a_run(const std::string& path, const std::string& why) {
  throw NotARunError("HDF5 file '" + path + "': " + why);
}

// A dataset the trajectory needs: present, numeric, of the given rank, with inner dimensions
// `inner` (0: any); else NotARunError naming what is wrong.
OpenDataset need(const Ctx& c, hid_t file, const std::string& name, std::size_t rank, std::vector<hsize_t> inner) {
  if (!object_exists(c, file, name)) not_a_run(c.path(), "has no dataset " + name + " (not a chute-sim run, or not a complete one)");
  Handle obj(c.check(H5Oopen(file, name.c_str(), H5P_DEFAULT), "opening " + name), H5Oclose);
  if (H5Iget_type(obj.get()) != H5I_DATASET) not_a_run(c.path(), name + " is not a dataset");
  obj.reset();
  OpenDataset d = open_numeric(c, file, name);
  bool ok = d.dims.size() == rank;
  for (std::size_t i = 0; ok && i < inner.size(); ++i) ok = inner[i] == 0 || d.dims[i + 1] == inner[i];
  if (!ok) {
    std::string expected = "(frames";
    for (hsize_t v : inner) expected += ", " + (v == 0 ? std::string("any") : std::to_string(v));
    not_a_run(c.path(), "dataset " + name + " has shape " + shape_string(d.dims) + ", expected " + expected + ")");
  }
  return d;
}

// Whether every chunk of row k of a chunked dataset was written (an unwritten chunk reads as
// zeros without an error: a kill between a frame's extent and its data reaching the disk).
bool row_written(const OpenDataset& d, hsize_t k) {
  Handle dcpl(H5Dget_create_plist(d.ds.get()), H5Pclose);
  if (!dcpl.valid() || H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return true;
  const int rank = static_cast<int>(d.dims.size());
  std::vector<hsize_t> chunk(d.dims.size(), 1), offset(d.dims.size(), 0);
  if (H5Pget_chunk(dcpl.get(), rank, chunk.data()) < 0) return false;
  offset[0] = k;
  bool written = true;
  auto visit = [&](auto&& self, std::size_t dim) -> void {
    if (!written) return;
    if (dim == d.dims.size()) {
      hsize_t bytes = 0;
      if (H5Dget_chunk_storage_size(d.ds.get(), offset.data(), &bytes) < 0 || bytes == 0) written = false;
      return;
    }
    for (hsize_t o = 0; o < d.dims[dim]; o += chunk[dim]) {
      offset[dim] = o;
      self(self, dim + 1);
    }
  };
  visit(visit, 1);
  H5Eclear2(H5E_DEFAULT);
  return written;
}

// Row k of a (rows, n) dataset.
template <typename T>
void read_row(const Ctx& c, const OpenDataset& d, const std::string& name, hsize_t k, hid_t mem_type, std::vector<T>& out) {
  const hsize_t n = d.dims[1];
  out.resize(n);
  if (n == 0) return;
  Handle fspace = own_space(c, H5Dget_space(d.ds.get()), "getting the dataspace of " + name);
  const hsize_t start[2] = {k, 0}, count[2] = {1, n};
  c.check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), "selecting row of " + name);
  Handle mspace = own_space(c, H5Screate_simple(1, &n, nullptr), "creating a memory dataspace");
  c.check(H5Dread(d.ds.get(), mem_type, mspace.get(), fspace.get(), H5P_DEFAULT, out.data()),
          "reading frame " + std::to_string(k) + " of " + name);
}

double read_attr_double(const Ctx& c, hid_t loc, const std::string& name) {
  Handle attr = own_attr(c, H5Aopen(loc, name.c_str(), H5P_DEFAULT), "opening attribute " + name);
  double v = 0;
  c.check(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v), "reading attribute " + name);
  return v;
}

// How many of the first `rows` frames are complete: trailing rows whose chunks were never
// written, and rows from the first step that does not increase on, are dropped.
std::size_t complete_rows(std::size_t rows, const std::vector<const OpenDataset*>& datasets, std::vector<double>& steps) {
  while (rows > 0 && !std::all_of(datasets.begin(), datasets.end(),
                                  [&](const OpenDataset* d) { return row_written(*d, rows - 1); }))
    --rows;
  for (std::size_t k = 1; k < rows; ++k)
    if (!(steps[k] > steps[k - 1])) rows = k;
  steps.resize(rows);
  return rows;
}

}  // namespace

struct TrajectoryReader::Impl {
  Ctx c;
  Handle file;
  TrajectoryInfo info;
  OpenDataset position, velocity, omega, image, cluster_ids;
  std::vector<double> radius, mass, inertia, bed_x, bed_y, bed_radius;
  std::string scene_resolved_yaml;
  explicit Impl(const std::string& path) : c(path) {}
};

TrajectoryReader::TrajectoryReader(const std::string& path) : impl_(std::make_unique<Impl>(path)) {
  Impl& m = *impl_;
  const Ctx& c = m.c;
  m.file = open_for_reading(c, path);
  const hid_t f = m.file.get();
  TrajectoryInfo& info = m.info;
  info.path = path;
  if (!object_exists(c, f, "/parameters/run_status") || !object_exists(c, f, "/particles/flow"))
    not_a_run(path, "is not a chute-sim run (no /parameters/run_status or /particles/flow)");
  {
    Handle status = own_group(c, H5Gopen2(f, "/parameters/run_status", H5P_DEFAULT), "opening /parameters/run_status");
    if (H5Aexists(status.get(), "status") > 0) info.status = read_attr_string(c, status.get(), "status");
    Handle p = own_group(c, H5Gopen2(f, "/parameters", H5P_DEFAULT), "opening /parameters");
    if (H5Aexists(p.get(), "chute_length_m") <= 0) not_a_run(path, "has no attribute /parameters@chute_length_m");
    info.chute_length = read_attr_double(c, p.get(), "chute_length_m");
    if (H5Lexists(p.get(), "scene_resolved_yaml", H5P_DEFAULT) > 0)
      m.scene_resolved_yaml = read_dataset_string(c, p.get(), "scene_resolved_yaml");
    if (H5Aexists(p.get(), "angle_deg") > 0) info.angle_deg = read_attr_double(c, p.get(), "angle_deg");
    H5Eclear2(H5E_DEFAULT);
  }
  m.position = need(c, f, kPosition, 3, {0, 2});
  const hsize_t n = m.position.dims[1];
  info.discs = n;
  m.velocity = need(c, f, kVelocity, 3, {n, 2});
  m.omega = need(c, f, kOmega, 2, {n});
  m.image = need(c, f, kImage, 3, {n, 2});
  OpenDataset steps = need(c, f, kSteps, 1, {});
  OpenDataset times = need(c, f, kTimes, 1, {});
  OpenDataset radius = need(c, f, "/particles/flow/radius", 1, {});
  if (radius.dims[0] != n) not_a_run(path, "/particles/flow/radius has " + std::to_string(radius.dims[0]) + " rows for " + std::to_string(n) + " discs");
  m.radius = read_all(c, radius, "/particles/flow/radius");
  m.mass = read_vector(c, f, "/particles/flow/mass", n);
  m.inertia = read_vector(c, f, "/particles/flow/moment_of_inertia", n);
  OpenDataset bed = need(c, f, "/particles/bed/position", 2, {2});
  read_pair_columns(c, bed, "/particles/bed/position", 0, m.bed_x, m.bed_y);
  info.bed_discs = bed.dims[0];
  OpenDataset bed_radius = need(c, f, "/particles/bed/radius", 1, {});
  if (bed_radius.dims[0] != info.bed_discs) not_a_run(path, "/particles/bed/radius does not match /particles/bed/position");
  m.bed_radius = read_all(c, bed_radius, "/particles/bed/radius");
  {
    Handle g = own_group(c, H5Gopen2(f, "/particles/bed", H5P_DEFAULT), "opening /particles/bed");
    if (H5Aexists(g.get(), "bed_type") > 0) info.bed_type = read_attr_string(c, g.get(), "bed_type");
    H5Eclear2(H5E_DEFAULT);
  }

  TrajectoryExtents& e = info.extents;
  e.position = m.position.dims[0], e.velocity = m.velocity.dims[0], e.angular_velocity = m.omega.dims[0];
  e.image = m.image.dims[0], e.steps = steps.dims[0], e.times = times.dims[0];
  std::size_t rows = std::min({e.position, e.velocity, e.angular_velocity, e.image, e.steps, e.times});
  rows = std::min<std::size_t>({rows, written_rows(c, m.position, kPosition), written_rows(c, m.velocity, kVelocity),
                   written_rows(c, m.omega, kOmega), written_rows(c, m.image, kImage), written_rows(c, steps, kSteps),
                   written_rows(c, times, kTimes)});
  std::vector<double> step_values = read_first_rows(c, steps, kSteps, rows);
  rows = complete_rows(rows, {&m.position, &m.velocity, &m.omega, &m.image}, step_values);
  info.frames = rows;
  for (double s : step_values) info.steps.push_back(static_cast<long>(s));
  info.times = read_first_rows(c, times, kTimes, rows);

  if (object_exists(c, f, kClusterIds)) {
    info.has_clusters = true;
    m.cluster_ids = need(c, f, kClusterIds, 2, {n});
    OpenDataset cluster_steps = need(c, f, kClusterSteps, 1, {});
    e.cluster_ids = m.cluster_ids.dims[0];
    std::size_t crows = std::min<std::size_t>({e.cluster_ids, written_rows(c, m.cluster_ids, kClusterIds),
                                  written_rows(c, cluster_steps, kClusterSteps)});
    std::vector<double> cs = read_first_rows(c, cluster_steps, kClusterSteps, crows);
    crows = complete_rows(crows, {&m.cluster_ids}, cs);
    for (double s : cs) info.cluster_steps.push_back(static_cast<long>(s));
  }
  info.cluster_frame_of.assign(info.frames, -1);
  std::size_t next = 0;
  for (std::size_t k = 0; k < info.frames; ++k) {
    while (next < info.cluster_steps.size() && info.cluster_steps[next] <= info.steps[k]) ++next;
    info.cluster_frame_of[k] = static_cast<long>(next) - 1;
  }
}

TrajectoryReader::~TrajectoryReader() = default;

const TrajectoryInfo& TrajectoryReader::info() const { return impl_->info; }
const std::vector<double>& TrajectoryReader::radius() const { return impl_->radius; }
const std::vector<double>& TrajectoryReader::bed_x() const { return impl_->bed_x; }
const std::vector<double>& TrajectoryReader::bed_y() const { return impl_->bed_y; }
const std::vector<double>& TrajectoryReader::bed_radius() const { return impl_->bed_radius; }
const std::vector<double>& TrajectoryReader::mass() const { return impl_->mass; }
const std::vector<double>& TrajectoryReader::inertia() const { return impl_->inertia; }
const std::string& TrajectoryReader::scene_resolved_yaml() const { return impl_->scene_resolved_yaml; }

void TrajectoryReader::read_positions(std::size_t k, std::vector<double>& x, std::vector<double>& y) const {
  const Impl& m = *impl_;
  if (k >= m.info.frames) throw IoError("frame " + std::to_string(k) + " is past the file's complete frames");
  read_pair_columns(m.c, m.position, kPosition, k, x, y);
}

void TrajectoryReader::read_velocities(std::size_t k, std::vector<double>& vx, std::vector<double>& vy) const {
  const Impl& m = *impl_;
  if (k >= m.info.frames) throw IoError("frame " + std::to_string(k) + " is past the file's complete frames");
  read_pair_columns(m.c, m.velocity, kVelocity, k, vx, vy);
}

void TrajectoryReader::read_frame(std::size_t k, TrajectoryFrame& frame) const {
  const Impl& m = *impl_;
  read_positions(k, frame.x, frame.y);
  read_velocities(k, frame.vx, frame.vy);
  read_row(m.c, m.omega, kOmega, k, H5T_NATIVE_DOUBLE, frame.omega);
  frame.step = m.info.steps[k];
  frame.time = m.info.times[k];
}

void TrajectoryReader::read_cluster_ids(std::size_t c, std::vector<std::int32_t>& ids) const {
  const Impl& m = *impl_;
  if (c >= m.info.cluster_steps.size()) throw IoError("cluster frame " + std::to_string(c) + " is past the file's complete cluster frames");
  read_row(m.c, m.cluster_ids, kClusterIds, c, H5T_NATIVE_INT32, ids);
}

// ----- text exports -----------------------------------------------------------------------------

namespace {

// Numbers in their shortest form that reads back to the same double (std::to_chars).
class Line {
 public:
  Line& num(double v) {
    sep();
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    text_.append(buf, r.ptr);
    return *this;
  }
  Line& num(long v) {
    sep();
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    text_.append(buf, r.ptr);
    return *this;
  }
  Line& word(const char* w) {
    sep();
    text_ += w;
    return *this;
  }
  void end() {
    text_ += '\n';
    first_ = true;
  }
  std::string& text() { return text_; }

 private:
  void sep() {
    if (!first_) text_ += ' ';
    first_ = false;
  }
  std::string text_;
  bool first_ = true;
};

std::string formatted(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

constexpr std::size_t kTextBlock = 1 << 20;

// The output file, written under a temporary name beside it and renamed when complete.
class StagedText {
 public:
  StagedText(const std::string& output, bool overwrite) : output_(output) {
    std::error_code ec;
    if (std::filesystem::exists(output, ec) && !overwrite)
      throw UsageError(existing_output_refusal(output));
    staging_ = output + ".part-" + std::to_string(::getpid());
    file_ = std::fopen(staging_.c_str(), "wb");
    if (file_ == nullptr) throw IoError("cannot create " + staging_ + ": " + std::strerror(errno));
  }
  ~StagedText() {
    if (file_ != nullptr) std::fclose(file_);
    if (!done_) std::remove(staging_.c_str());
  }
  void write(const std::string& text) {
    if (std::fwrite(text.data(), 1, text.size(), file_) != text.size())
      throw IoError("writing " + staging_ + " failed: " + std::strerror(errno));
  }
  void commit() {
    const int closed = std::fclose(file_);
    file_ = nullptr;
    if (closed != 0) throw IoError("writing " + staging_ + " failed: " + std::strerror(errno));
    if (std::rename(staging_.c_str(), output_.c_str()) != 0)
      throw IoError("renaming " + staging_ + " to " + output_ + " failed: " + std::strerror(errno));
    done_ = true;
  }

 private:
  std::string output_, staging_;
  std::FILE* file_ = nullptr;
  bool done_ = false;
};

// The mass of a flow disc of each radius in `radii`: a flow disc's mass per area (a disc's mass
// grows as r^2, docs/guide/scenes.md) times the area; 1 kg where there is no flow disc to scale.
std::vector<double> mass_for_radius(const std::vector<double>& mass, const std::vector<double>& radius,
                                    const std::vector<double>& radii) {
  std::vector<double> out(radii.size(), 1.0);
  const double per_area = mass.empty() ? 0.0 : mass[0] / (radius[0] * radius[0]);
  if (per_area > 0)
    for (std::size_t i = 0; i < radii.size(); ++i) out[i] = per_area * radii[i] * radii[i];
  return out;
}

}  // namespace

TextExportSummary export_text(const std::string& path, const TextExportOptions& options) {
  const TrajectoryReader reader(path);
  const TrajectoryInfo& info = reader.info();
  if (info.frames == 0)
    throw UsageError(path + " holds no complete trajectory frame (the scene's output.trajectory_interval was 0, or "
                            "the run stopped before its first flush)");
  if (options.output.empty()) throw UsageError("export needs an output file (-o)");
  refuse_unsafe_output(options.output, {{path, "the run it reads"}});
  const std::size_t n = info.discs, nbed = info.bed_discs;
  const std::vector<double>& radius = reader.radius();
  const std::vector<double>& bx = reader.bed_x();
  const std::vector<double>& by = reader.bed_y();
  const std::vector<double>& br = reader.bed_radius();
  const std::vector<double>& mass = reader.mass();
  const std::vector<double> bed_mass = mass_for_radius(mass, radius, br);

  // The cell's y extent: from the lowest bed disc bottom to the highest disc top of any frame.
  double y_min = options.y_min, height = options.height;
  if (height <= 0) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i = 0; i < nbed; ++i) lo = std::min(lo, by[i] - br[i]), hi = std::max(hi, by[i] + br[i]);
    std::vector<double> x, y;
    for (std::size_t k = 0; k < info.frames; ++k) {
      reader.read_positions(k, x, y);
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(y[i])) lo = std::min(lo, y[i] - radius[i]), hi = std::max(hi, y[i] + radius[i]);
    }
    if (!(hi > lo)) lo = 0, hi = 1;
    y_min = lo;
    height = hi - lo;
  }
  const double length = info.chute_length;
  StagedText out(options.output, options.overwrite);
  TrajectoryFrame frame;
  Line line;
  const bool xyz = options.format == TextFormat::extxyz;
  const std::string cell_header =
      xyz ? "Lattice=\"" + formatted(length) + " 0 0 0 " + formatted(height) + " 0 0 0 1\" Origin=\"0 " + formatted(y_min) +
                " -0.5\" Properties=id:I:1:type:I:1:pos:R:3:velo:R:3:radius:R:1:omega:R:3:masses:R:1:momenta:R:3 pbc=\"T F F\""
          : "ITEM: BOX BOUNDS pp ff pp\n0 " + formatted(length) + "\n" + formatted(y_min) + " " + formatted(y_min + height) +
                "\n-0.5 0.5\nITEM: ATOMS id type x y z vx vy vz radius omegaz\n";
  for (std::size_t k = 0; k < info.frames; ++k) {
    reader.read_frame(k, frame);
    line.text().clear();
    if (xyz) {
      line.num(static_cast<long>(n + nbed)).end();
      line.text() += cell_header + " Time=" + formatted(frame.time) + " step=" + std::to_string(frame.step) + '\n';
    } else {
      // LAMMPS's reader (read_dump, rerun) takes TIME only before TIMESTEP, as its own dumps with
      // dump_modify time yes write them.
      line.text() += "ITEM: TIME\n" + formatted(frame.time) + "\nITEM: TIMESTEP\n" + std::to_string(frame.step) +
                     "\nITEM: NUMBER OF ATOMS\n" + std::to_string(n + nbed) + '\n' + cell_header;
    }
    // LAMMPS ids start at 1; the extended XYZ ids are the file's disc indices.
    const long first_id = xyz ? 0 : 1;
    for (std::size_t i = 0; i < n; ++i) {
      line.num(first_id + static_cast<long>(i)).num(1L).num(frame.x[i]).num(frame.y[i]).num(0.0);
      line.num(frame.vx[i]).num(frame.vy[i]).num(0.0).num(radius[i]);
      if (xyz) line.num(0.0).num(0.0);
      line.num(frame.omega[i]);
      // ASE's names: its get_velocities() is momenta / masses (velo is OVITO's, kept exact).
      if (xyz) line.num(mass[i]).num(mass[i] * frame.vx[i]).num(mass[i] * frame.vy[i]).num(0.0);
      line.end();
      if (line.text().size() > kTextBlock) {  // a frame of 10^6 discs is 150 MB of text: written as it comes
        out.write(line.text());
        line.text().clear();
      }
    }
    for (std::size_t i = 0; i < nbed; ++i) {
      line.num(first_id + static_cast<long>(n + i)).num(2L).num(bx[i]).num(by[i]).num(0.0);
      line.num(0.0).num(0.0).num(0.0).num(br[i]);
      if (xyz) line.num(0.0).num(0.0);
      line.num(0.0);
      // A fixed bed disc never moves: momenta 0, and the mass a flow disc of its size has (a
      // positive one, so that momenta / masses is 0).
      if (xyz) line.num(bed_mass[i]).num(0.0).num(0.0).num(0.0);
      line.end();
    }
    out.write(line.text());
    if (options.progress) options.progress(k + 1, info.frames);
  }
  out.commit();
  TextExportSummary s;
  s.frames = info.frames, s.discs = n, s.bed_discs = nbed, s.y_min = y_min, s.height = height, s.output = options.output;
  return s;
}

}  // namespace chute
