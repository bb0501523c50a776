#include "io/xdmf_writer.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>

#include "io/frame_export.hpp"
#include "io/h5_toolkit.hpp"

namespace chute {
using namespace h5;
namespace fs = std::filesystem;
namespace {

// The first line after the XML declaration of every sidecar: how chute-sim knows one of its own.
constexpr const char* kMarker = "chute-sim XDMF sidecar";
constexpr const char* kDataMarker = "chute-sim XDMF sidecar data";

std::string xml_escaped(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += ch;
    }
  }
  return out;
}

// How the sidecar names `target`: relative to the sidecar's folder when it can be, else absolute.
// XDMF splits a heavy-data reference at its first ':' and a selection at '|'.
std::string reference_to(const std::string& target, const std::string& xdmf_path) {
  std::error_code ec;
  const fs::path absolute_target = fs::absolute(target, ec);
  const fs::path folder = fs::absolute(xdmf_path, ec).parent_path();
  fs::path rel = fs::relative(absolute_target, folder, ec);
  const std::string name = (ec || rel.empty()) ? absolute_target.string() : rel.string();
  if (name.find_first_of(":|\n") != std::string::npos)
    throw IoError("the path '" + name + "' holds a ':', '|' or a line break, which an XDMF reference cannot: rename it");
  return xml_escaped(name);
}

bool starts_with_marker(const std::string& path, const char* marker) {
  std::ifstream in(path);
  std::string head(512, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  return head.find(marker) != std::string::npos;
}

bool is_our_data(const std::string& path) {
  prepare_hdf5();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return false;
  }
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  bool ours = false;
  if (file.valid() && H5Aexists(file.get(), "written_by") > 0) {
    try {
      ours = read_attr_string(Ctx(path), file.get(), "written_by") == kDataMarker;
    } catch (const IoError&) {
    }
  }
  H5Eclear2(H5E_DEFAULT);
  return ours;
}

// A file in the way that chute-sim did not write is never replaced.
void check_replaceable(const std::string& xdmf, const std::string& data) {
  std::error_code ec;
  if (fs::exists(xdmf, ec) && !starts_with_marker(xdmf, kMarker))
    throw IoError(xdmf + " exists and is not a chute-sim XDMF sidecar; it is left as it is (move it, or give -o)");
  if (fs::exists(data, ec) && !is_our_data(data))
    throw IoError(data + " exists and was not written by chute-sim; it is left as it is (move it, or give -o)");
}

// A file written under a temporary name beside its destination, removed unless committed.
struct Staged {
  std::string final_path, staging;
  bool committed = false;
  explicit Staged(std::string path) : final_path(std::move(path)), staging(final_path + ".part-" + std::to_string(::getpid())) {}
  ~Staged() {
    if (!committed) std::remove(staging.c_str());
  }
  void commit() {
    if (std::rename(staging.c_str(), final_path.c_str()) != 0)
      throw IoError("renaming " + staging + " to " + final_path + " failed: " + std::strerror(errno));
    committed = true;
  }
};

void write_int_range(const Ctx& c, hid_t file, const char* name, std::size_t n) {
  std::vector<std::int32_t> ids(n);
  std::iota(ids.begin(), ids.end(), 0);
  const hsize_t dims = n;
  Handle space = own_space(c, H5Screate_simple(1, &dims, nullptr), std::string("creating the dataspace of ") + name);
  Handle ds = own_dataset(c, H5Dcreate2(file, name, H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                          std::string("creating dataset ") + name);
  if (n > 0) c.check(H5Dwrite(ds.get(), H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, ids.data()), std::string("writing ") + name);
}

// RUN.xdmf.hdf5: the speed of every complete frame and the point indices.
void write_data_file(const TrajectoryReader& reader, const std::string& staging, const std::string& run_name,
                     const XdmfOptions& options) {
  const TrajectoryInfo& info = reader.info();
  const Ctx c(staging);
  prepare_hdf5();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Handle file(H5Fcreate(staging.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) c.fail("cannot create it");
  attr_string(c, file.get(), "written_by", kDataMarker);
  attr_string(c, file.get(), "source", run_name);
  attr_string(c, file.get(), "description",
              "derived data of the XDMF sidecar beside it: speed = |velocity| per frame (float32), disc_id and "
              "bed_id = 0..n-1 (the Polyvertex connectivity); rewritten by `chute-sim export RUN.h5 --xdmf`");
  attr_int64(c, file.get(), "frames", static_cast<std::int64_t>(info.frames));
  write_int_range(c, file.get(), "disc_id", info.discs);
  write_int_range(c, file.get(), "bed_id", info.bed_discs);
  Series speed(c, file.get(), "speed", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {info.discs}, true);
  attr_string(c, speed.id(), "unit", "m/s");
  std::vector<double> vx, vy;
  std::vector<float> values(info.discs);
  for (std::size_t k = 0; k < info.frames; ++k) {
    reader.read_velocities(k, vx, vy);
    for (std::size_t i = 0; i < info.discs; ++i) values[i] = static_cast<float>(std::hypot(vx[i], vy[i]));
    speed.append(c, values.data());
    if (options.progress) options.progress(k + 1, info.frames);
  }
  c.check(speed.close(), "closing dataset speed");
  if (file.reset() < 0) c.fail("closing it failed");
}

class Xml {
 public:
  explicit Xml(const std::string& staging) : staging_(staging), out_(staging, std::ios::binary) {
    if (!out_) throw IoError("cannot create " + staging + ": " + std::strerror(errno));
  }
  Xml& operator<<(const std::string& s) {
    out_ << s;
    return *this;
  }
  void close() {
    out_.close();
    if (!out_) throw IoError("writing " + staging_ + " failed: " + std::strerror(errno));
  }

 private:
  std::string staging_;
  std::ofstream out_;
};

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string item(const std::string& dims, const char* type, int precision, const std::string& content) {
  return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + type + "\" Precision=\"" + std::to_string(precision) +
         "\" Format=\"HDF\">" + content + "</DataItem>";
}

std::string attribute(const char* name, const char* type, const std::string& data_item) {
  return "      <Attribute Name=\"" + std::string(name) + "\" AttributeType=\"" + type + "\" Center=\"Node\">" + data_item +
         "</Attribute>\n";
}

}  // namespace

std::string xdmf_data_path(const std::string& xdmf_path) { return xdmf_path + ".hdf5"; }

XdmfPaths xdmf_paths_for(const std::string& run_path) {
  fs::path p(run_path);
  std::string xdmf = p.extension() == ".xdmf" ? run_path + ".xdmf" : p.replace_extension(".xdmf").string();
  return {xdmf, xdmf_data_path(xdmf)};
}

XdmfSidecar write_xdmf_sidecar(const std::string& run_path, const XdmfOptions& options) {
  const TrajectoryReader reader(run_path);
  const TrajectoryInfo& info = reader.info();
  if (info.frames == 0)
    throw UsageError(run_path + " holds no complete trajectory frame (the scene's output.trajectory_interval was 0, "
                                "or the run stopped before its first flush): there is nothing for a viewer");
  XdmfPaths paths = options.xdmf_path.empty() ? xdmf_paths_for(run_path)
                                              : XdmfPaths{options.xdmf_path, xdmf_data_path(options.xdmf_path)};
  std::vector<InputFile> inputs = options.inputs;
  inputs.push_back({run_path, "the run it reads"});
  refuse_unsafe_output(paths.xdmf, inputs);
  refuse_unsafe_output(paths.data, inputs);
  check_replaceable(paths.xdmf, paths.data);
  const std::string run_ref = reference_to(run_path, paths.xdmf);
  const std::string data_ref = reference_to(paths.data, paths.xdmf);

  Staged data(paths.data), xdmf(paths.xdmf);
  write_data_file(reader, data.staging, fs::path(run_path).filename().string(), options);

  const std::size_t n = info.discs, nbed = info.bed_discs, frames = info.frames;
  const TrajectoryExtents& e = info.extents;
  const std::string ns = std::to_string(n), nbs = std::to_string(nbed);
  Xml x(xdmf.staging);
  // No file name in the comment: "--" may not appear in one.
  x << "<?xml version=\"1.0\" ?>\n<!-- " << kMarker << " (docs/guide/viewing.md). It points into the run's file named "
    << "by source below: keep the two side by side. chute-sim export RUN.h5 (option xdmf) writes it again. -->\n"
    << "<Xdmf Version=\"3.0\">\n  <Domain Name=\"chute-sim run\">\n"
    << "    <Information Name=\"source\" Value=\"" << run_ref << "\"/>\n"
    << "    <Information Name=\"frames\" Value=\"" << std::to_string(frames) << "\"/>\n"
    << "    <Information Name=\"chute_length_m\" Value=\"" << number(info.chute_length) << "\"/>\n"
    << "    <Information Name=\"angle_deg\" Value=\"" << number(info.angle_deg) << "\"/>\n"
    << "    <Information Name=\"run_status\" Value=\"" << xml_escaped(info.status) << "\"/>\n"
    << "    <Grid Name=\"flow\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  const std::string topology = "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + ns +
                               "\" NodesPerElement=\"1\">" + item(ns, "Int", 4, data_ref + ":/disc_id") + "</Topology>\n";
  const std::string radius = attribute("radius", "Scalar", item(ns, "Float", 8, run_ref + ":/particles/flow/radius"));
  const std::string disc_id = attribute("disc_id", "Scalar", item(ns, "Int", 4, data_ref + ":/disc_id"));
  auto pairs = [&](const char* dataset, std::size_t k, std::size_t rows) {
    return item(ns + " 2", "Float", 8,
                run_ref + ":" + dataset + "|" + std::to_string(k) + " 0 0:1 1 1:1 " + ns + " 2:" + std::to_string(rows) + " " + ns + " 2");
  };
  auto row = [&](const std::string& file_ref, const char* dataset, const char* type, int precision, std::size_t k, std::size_t rows) {
    return item(ns, type, precision,
                file_ref + ":" + dataset + "|" + std::to_string(k) + " 0:1 1:1 " + ns + ":" + std::to_string(rows) + " " + ns);
  };
  for (std::size_t k = 0; k < frames; ++k) {
    std::string g = "    <Grid Name=\"flow " + std::to_string(k) + "\" GridType=\"Uniform\">\n      <Time Value=\"" +
                    number(info.times[k]) + "\"/>\n      <Information Name=\"step\" Value=\"" + std::to_string(info.steps[k]) + "\"/>\n";
    const long c = info.cluster_frame_of[k];
    if (c >= 0)
      g += "      <Information Name=\"cluster_step\" Value=\"" + std::to_string(info.cluster_steps[static_cast<std::size_t>(c)]) + "\"/>\n";
    g += topology;
    g += "      <Geometry GeometryType=\"XY\">" + pairs("/particles/flow/position/value", k, e.position) + "</Geometry>\n";
    g += attribute("velocity", "Vector", pairs("/particles/flow/velocity/value", k, e.velocity));
    g += attribute("speed", "Scalar", row(data_ref, "/speed", "Float", 4, k, frames));
    g += attribute("angular_velocity", "Scalar", row(run_ref, "/particles/flow/angular_velocity/value", "Float", 8, k, e.angular_velocity));
    g += radius + disc_id;
    g += attribute("image_x", "Scalar",
                   item(ns, "Int", 4,
                        run_ref + ":/particles/flow/image/value|" + std::to_string(k) + " 0 0:1 1 1:1 " + ns + " 1:" +
                            std::to_string(e.image) + " " + ns + " 2"));
    if (c >= 0)
      g += attribute("cluster_id", "Scalar",
                     row(run_ref, "/observables/clusters/cluster_id", "Int", 4, static_cast<std::size_t>(c), e.cluster_ids));
    g += "    </Grid>\n";
    x << g;
  }
  x << "    </Grid>\n";
  if (nbed > 0) {
    // The bed at every frame's time, so that a reader of the temporal collections shows it throughout.
    const std::string bed = "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + nbs + "\" NodesPerElement=\"1\">" +
                            item(nbs, "Int", 4, data_ref + ":/bed_id") + "</Topology>\n      <Geometry GeometryType=\"XY\">" +
                            item(nbs + " 2", "Float", 8, run_ref + ":/particles/bed/position") + "</Geometry>\n" +
                            attribute("radius", "Scalar", item(nbs, "Float", 8, run_ref + ":/particles/bed/radius")) +
                            attribute("bed_id", "Scalar", item(nbs, "Int", 4, data_ref + ":/bed_id"));
    x << "    <Grid Name=\"bed\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (std::size_t k = 0; k < frames; ++k)
      x << "    <Grid Name=\"bed " + std::to_string(k) + "\" GridType=\"Uniform\">\n      <Time Value=\"" + number(info.times[k]) +
               "\"/>\n" + bed + "    </Grid>\n";
    x << "    </Grid>\n";
  }
  x << "  </Domain>\n</Xdmf>\n";
  x.close();
  data.commit();
  xdmf.commit();
  XdmfSidecar s;
  s.paths = paths, s.frames = frames, s.discs = n, s.bed_discs = nbed, s.clusters = info.has_clusters;
  return s;
}

bool remove_xdmf_sidecar(const std::string& run_path) noexcept {
  try {
    const XdmfPaths paths = xdmf_paths_for(run_path);
    bool removed = false;
    std::error_code ec;
    // Only a regular file is read for its marker: opening a FIFO would wait for a writer.
    if (fs::is_regular_file(paths.xdmf, ec) && starts_with_marker(paths.xdmf, kMarker)) removed = fs::remove(paths.xdmf, ec) || removed;
    if (fs::is_regular_file(paths.data, ec) && is_our_data(paths.data)) removed = fs::remove(paths.data, ec) || removed;
    return removed;
  } catch (...) {
    return false;
  }
}

}  // namespace chute
