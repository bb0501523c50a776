#pragma once
// The XDMF sidecar of a run: RUN.xdmf beside RUN.h5, a small text file that lets ParaView (its
// Xdmf3 readers) and any libxdmf3 program open the run directly. It points into the run's own
// datasets (HDF5 hyperslabs, one per frame: no trajectory data is copied). What the run's file
// does not hold is in RUN.xdmf.hdf5 beside it: each frame's speed |v| (float32; XDMF 3 functions
// cannot compute a square root), and the point indices the Polyvertex topology needs.
//
// Layout (docs/guide/viewing.md): two temporal collections in one domain, "flow" (one Uniform grid
// per complete frame: Time, XY geometry, attributes velocity (2 components), speed,
// angular_velocity, radius, disc_id, image_x and, when the scene tracked clusters, cluster_id of
// the newest cluster frame at or before the frame) and "bed" (the fixed bed discs at every
// frame's time: radius, bed_id). Geometry is XY: ParaView places it at z = 0. Written under
// temporary names and renamed into place; a run calls it after its file is closed.

#include <functional>
#include <string>
#include <vector>

#include "io/file_identity.hpp"

namespace chute {

struct XdmfPaths {
  std::string xdmf, data;  // RUN.xdmf and RUN.xdmf.hdf5
};
// RUN.h5 -> RUN.xdmf (the extension replaced; RUN.xdmf.xdmf for a run file named RUN.xdmf),
// and the data file beside any XDMF path X: X.hdf5.
XdmfPaths xdmf_paths_for(const std::string& run_path);
std::string xdmf_data_path(const std::string& xdmf_path);

struct XdmfOptions {
  std::string xdmf_path;  // empty: beside the run (xdmf_paths_for)
  std::function<void(std::size_t done, std::size_t total)> progress;  // after each frame's speed
  std::vector<InputFile> inputs;  // besides the run, what the sidecar must never replace (a run's scene)
};

struct XdmfSidecar {
  XdmfPaths paths;
  std::size_t frames = 0, discs = 0, bed_discs = 0;
  bool clusters = false;
};

// Writes the sidecar of the complete frames of `run_path` (a killed run: up to its last
// complete frame). Replaces an older sidecar of chute-sim's, never another file, an input or
// anything but a regular file. Throws IoError (unreadable file, a file in the way, a failed
// write), NotARunError (io/frame_export.hpp),
// UsageError (no complete trajectory frame).
XdmfSidecar write_xdmf_sidecar(const std::string& run_path, const XdmfOptions& options = {});

// Removes the sidecar beside `run_path` if chute-sim wrote it (a run without trajectories that
// replaced an older run's file); returns whether there was one. Never throws.
bool remove_xdmf_sidecar(const std::string& run_path) noexcept;

}  // namespace chute
