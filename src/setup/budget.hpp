#pragma once
// What a run will cost, known before it starts: its memory at the peak, held against the
// machine's physical memory (a scene that cannot fit is a SceneError before any work, never a
// bad_alloc after gigabytes), and an upper bound of the size of its output file.

#include <string>

#include "core/machine.hpp"
#include "core/scene.hpp"

namespace chute {


// A run's memory at its peak, as an estimate with room (measured at 10^6 discs: 165 B per disc
// with velocity Verlet, 268 B with Gear and rotation, 80 B per bed disc). Neighbour pairs are
// counted for discs of about one size.
struct MemoryNeed {
  double flow_discs = 0, bed_discs = 0;
  double per_flow_disc = 0, per_bed_disc = 0;  // bytes
  double fixed = 0;  // bytes whatever the discs: the process, profile rows, kept energy samples
  double total() const { return flow_discs * per_flow_disc + bed_discs * per_bed_disc + fixed; }
};
MemoryNeed memory_need(const Scene& scene, double flow_discs, double bed_discs);

// Before the bed is built: throws SceneError naming chute.length_R when the bed alone (with
// what every run needs) does not fit `budget` bytes, or the observer key whose buffers do not.
void check_bed_fits(const Scene& scene, double budget = physical_memory_bytes());

// Before the flowing discs are placed (or once a start file's rows are counted): throws
// SceneError naming `key` when they do not fit with the bed; `what` names what set the count
// ("particles.count = 400").
void check_discs_fit(const Scene& scene, double flow_discs, const std::string& key, const std::string& what,
                     double budget = physical_memory_bytes());

// An upper bound of the output file in bytes: every dataset the scene makes the run write
// (io/layout.hpp and every observer's group, contacts and coarse-grained fields included) at its
// uncompressed size, padded to whole chunks, with the checkpoint's two slots, the last good
// state, the static data and the stored scene texts. The flowing discs' smallest and largest
// radii (m) bound how many contacts a frame can hold.
double output_bytes_bound(const Scene& scene, double flow_discs, double bed_discs, double radius_min,
                          double radius_max);

}  // namespace chute
