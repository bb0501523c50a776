#include "setup/budget.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/errors.hpp"
#include "core/format.hpp"
#include "setup/bed.hpp"

namespace chute {

namespace {

// ---- memory -------------------------------------------------------------------------------

// Per flowing disc, with room over what was measured: the state (11 doubles and the image
// counter), the neighbour origins, the cell list's entry and cell, the neighbour pairs and the
// writer's frame buffers.
constexpr double kDiscBytes = 256;
constexpr double kGearBytes = 128;       // Gear's 13 scaled derivatives (104 B)
constexpr double kFileStartBytes = 64;   // the start table and its checks while it is read
constexpr double kBedDiscBytes = 128;    // the bed's arrays, the engine's copy, its cell entries
constexpr double kProcessBytes = 64e6;   // libraries, HDF5's chunk caches, the scene
constexpr double kClusterPairBytes = 32; // a tracked pair: its list entry, run start and carry
constexpr double kClusterDiscBytes = 16; // labels and the union-find per disc
// The writer fills one chunk of 1024 records of each profile bin series at a time
// (io/h5_toolkit.hpp), and the accumulator keeps about 20 sums per bin.
constexpr double kProfileBinBytes = 8.0 * (1024 + 20);
constexpr double kKinkSampleBytes = 128;   // time and energy kept, then the fit's arrays
constexpr double kSteadySampleBytes = 48;  // a (time, energy) pair in the detector's deque
// A contact of a written frame: its entry in the contact list (core/contacts.hpp) and its row in
// the recorder's ten column buffers; a disc has about three in a dense flow, counted with room.
constexpr double kContactBytes = 96 + 68;
constexpr double kContactsPerDisc = 6;
// The coarse-grainer's sums, its fields and the previous record's (steadiness), per bin.
constexpr double kCgBinBytes = 8.0 * (30 + 30 + 30);

double energy_samples(const Scene& s) {
  const long every = s.output.energy_interval;
  return every > 0 ? std::floor(static_cast<double>(s.integration.steps) / static_cast<double>(every)) + 1 : 0;
}

long profile_bins(const Scene& s) {
  return std::max(1L, static_cast<long>(std::ceil(s.profiles.height_R / s.profiles.bin_width_R - 1e-9)));
}

// Pairs a disc has within the cluster rule's reach lambda R (and the list's 10 % skin): at most
// the discs whose centres fit, close-packed, in a circle of that radius plus R.
double cluster_pairs_per_disc(const Scene& s, double flow_discs) {
  const double reach = 1.1 * s.clusters.lambda + 1;
  const double neighbours = 0.9069 * reach * reach;  // pi / (2 sqrt 3): the densest packing
  return 0.5 * std::min(neighbours, std::max(flow_discs - 1, 0.0));
}

double profile_bytes(const Scene& s) {
  return s.profiles.interval > 0 ? static_cast<double>(profile_bins(s)) * kProfileBinBytes : 0;
}

// The coarse-grained fields' bins (observe/coarse_grain.cpp cg_grid), at least: below the bed's
// line as far as the widest kernel reaches (Lucy's, sqrt(10.5) w) and one more, then up to height_R.
double cg_bins(const Scene& s) {
  const Scene::CoarseGrain& cg = s.coarse_grain;
  const double reach_R = cg.kernel == CgKernel::heaviside ? 0.0 : std::sqrt(10.5) * cg.width_R;
  return std::ceil(reach_R / cg.bin_width_R) + 1 + std::max(1.0, std::ceil(cg.height_R / cg.bin_width_R));
}

double cg_bytes(const Scene& s) { return s.coarse_grain.interval > 0 ? cg_bins(s) * kCgBinBytes : 0; }

double contact_buffer_bytes_per_disc(const Scene& s) {
  return s.contacts.interval > 0 || s.coarse_grain.interval > 0 ? kContactsPerDisc * kContactBytes : 0;
}

double kink_bytes(const Scene& s) { return s.regime.detect_kink ? energy_samples(s) * kKinkSampleBytes : 0; }

// The steady-state detector keeps the samples of its two windows.
double steady_bytes(const Scene& s) {
  if (!(s.regime.steady_tolerance > 0) || s.output.energy_interval <= 0) return 0;
  const double per_window = s.regime.steady_window / (static_cast<double>(s.output.energy_interval) * s.integration.dt);
  return std::min(energy_samples(s), 2 * per_window + 2) * kSteadySampleBytes;
}

// A count as messages print it: every digit while they are few, else four significant ones.
std::string count_text(double n) {
  if (n >= 1e12) return brief(n);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f", n);
  return buf;
}

std::string physical_text(double budget) {
  return "this machine has " + brief_bytes(budget) + " of physical memory";
}

[[noreturn]] void too_large(const std::string& key, const std::string& message) {
  throw SceneError(key, 0, message);
}

// Buffers that do not depend on the discs, each against the budget on its own.
void check_fixed_fits(const Scene& s, double budget) {
  const double room = budget - kProcessBytes;
  if (profile_bytes(s) > room) {
    const double bins_fit = std::floor(std::max(room, 0.0) / kProfileBinBytes);
    too_large("profiles.bin_width_R",
              "profiles.bin_width_R = " + brief(s.profiles.bin_width_R) + ": " + std::to_string(profile_bins(s)) +
                  " bins need " + brief_bytes(profile_bytes(s)) + " (a 1024-record chunk of each bin series); " +
                  physical_text(budget) + ", enough for at most " + count_text(bins_fit) + " bins");
  }
  if (kink_bytes(s) > room) {
    const double samples_fit = std::floor(std::max(room, 0.0) / kKinkSampleBytes);
    too_large("output.energy_interval",
              "output.energy_interval = " + std::to_string(s.output.energy_interval) +
                  ": regime.detect_kink keeps every energy sample in memory, and " + count_text(energy_samples(s)) +
                  " samples (integration.steps / energy_interval + 1) need " + brief_bytes(kink_bytes(s)) + "; " +
                  physical_text(budget) + ", enough for at most " + count_text(samples_fit) +
                  " samples; valid: energy_interval >= " +
                  count_text(std::ceil(static_cast<double>(s.integration.steps) / std::max(samples_fit - 1, 1.0))));
  }
  if (steady_bytes(s) > room) {
    too_large("regime.steady_window",
              "regime.steady_window = " + brief(s.regime.steady_window) +
                  " s: the steady-state detector keeps two windows of energy samples, " +
                  brief_bytes(steady_bytes(s)) + "; " + physical_text(budget) +
                  "; shorten the window or raise output.energy_interval");
  }
}

// ---- output -------------------------------------------------------------------------------

// io/layout.hpp: uncompressed series grow by chunks of 1024 records; compressed ones (the
// trajectories, the cluster labels) hold one frame per chunk, split along the discs at 512 KiB.
constexpr double kChunkRecords = 1024;
constexpr double kTargetChunkBytes = 512 * 1024;
constexpr double kChunkOverhead = 128;    // the chunk's index entry and Fletcher32 checksum
constexpr double kDeflateGrowth = 1e-3;   // deflate's worst case on data it cannot shrink: 0.03 %
constexpr double kPaddingShare = 0.01;    // a chunk's zero padding, compressed
constexpr double kDatasetOverhead = 8192; // object header, attributes, the first index node
constexpr double kDatasets = 160;         // more than a run with every output on creates (111)
constexpr double kMaxSceneBytes = 1024 * 1024;     // the verbatim scene (scene_loader: 1 MiB)
constexpr double kMaxOverrideBytes = 2048 * 1024;  // the --set arguments (Linux's usual ARG_MAX)
constexpr double kResolvedSceneBytes = 16 * 1024;  // every key and its value, without initial.file
constexpr double kResolvedCopies = 3;              // /parameters and the two checkpoint slots
// A checkpoint slot (run/checkpoint.cpp checkpoint_of): 11 arrays per disc and the
// integrator's own, 13 for Gear with rotation.
constexpr double kCheckpointArrays = 11;
constexpr double kGearCheckpointArrays = 13;
constexpr double kCheckpointSlots = 2;
constexpr double kLastGoodDoubles = 7;  // position, velocity, image (N, 2), angular_velocity (N)
constexpr double kStaticFlowDoubles = 3;  // radius, mass, moment of inertia
constexpr double kStaticBedDoubles = 3;   // position (Nbed, 2), radius

// A chunk holds 1024 records, or as many as fit 512 KiB when a record is wide (the writer's
// chunk_shape in io/h5_toolkit.hpp), and only whole chunks are stored.
double plain_series(double records, double record_bytes) {
  if (records <= 0) return 0;
  const double per_chunk = std::clamp(std::floor(kTargetChunkBytes / record_bytes), 1.0, kChunkRecords);
  const double chunks = std::ceil(records / per_chunk);
  return chunks * (per_chunk * record_bytes + kChunkOverhead);
}

// The last chunk of a frame split along the discs is padded with the fill value (zeros), which
// deflate shrinks at least a hundredfold (its limit is about 1000:1).
double compressed_series(double frames, double discs, double disc_bytes) {
  if (frames <= 0) return 0;
  discs = std::max(discs, 1.0);
  const double per_chunk = std::clamp(std::floor(kTargetChunkBytes / disc_bytes), 1.0, discs);
  const double chunks = std::ceil(discs / per_chunk);
  const double data = discs * disc_bytes, padding = chunks * per_chunk * disc_bytes - data;
  return frames * (data * (1 + kDeflateGrowth) + padding * kPaddingShare + chunks * kChunkOverhead);
}

double frames_every(const Scene& s, long every) {
  return every > 0 ? std::floor(static_cast<double>(s.integration.steps) / static_cast<double>(every)) + 1 : 0;
}

double trajectory_bytes(const Scene& s, double n) {
  const double frames = frames_every(s, s.output.trajectory_interval);
  return 2 * plain_series(frames, 8) +                                  // step, time
         compressed_series(frames, n, 16) + compressed_series(frames, n, 8) +  // position, image
         compressed_series(frames, n, 16) + compressed_series(frames, n, 8);   // velocity, spin
}

double energy_bytes(const Scene& s) {
  return 9 * plain_series(frames_every(s, s.output.energy_interval), 8);  // 7 series, step, time
}

double profile_output_bytes(const Scene& s) {
  if (s.profiles.interval <= 0) return 0;
  const double records = std::floor(frames_every(s, s.profiles.interval) / static_cast<double>(s.profiles.average));
  const double bins = static_cast<double>(profile_bins(s));
  const double bin_series = s.clusters.interval > 0 ? 7 : 6;
  return 6 * plain_series(records, 8) + bin_series * plain_series(records, 8 * bins) + 8 * (bins + 1);
}

double cluster_output_bytes(const Scene& s, double n) {
  const double frames = frames_every(s, s.clusters.interval);
  // Clusters hold two discs or more: at most n / 2 sizes per frame.
  return 6 * plain_series(frames, 8) + compressed_series(frames, n, 4) +
         plain_series(frames * std::floor(n / 2), 8);
}

// The coarse-grained fields (observe/coarse_grain_record.cpp): per record the window's five
// cells, 30 doubles per bin over the 16 fields, and the two steadiness flags per bin.
double cg_output_bytes(const Scene& s) {
  if (s.coarse_grain.interval <= 0) return 0;
  const double records =
      std::floor(frames_every(s, s.coarse_grain.interval) / static_cast<double>(s.coarse_grain.average));
  const double bins = cg_bins(s);
  constexpr double kFieldDoubles[] = {1, 1, 1, 2, 4, 4, 4, 2, 1, 1, 1, 1, 1, 1, 1, 4};
  double fields = 0;
  for (double doubles : kFieldDoubles) fields += plain_series(records, 8 * doubles * bins);
  const double steady = s.coarse_grain.steady_tolerance > 0 ? 2 * plain_series(records, 4 * bins) : 0;
  return 5 * plain_series(records, 8) + fields + steady + 8 * (bins + 1);
}

// Flow discs a disc can touch at once. Touching centres are r_i + r_j <= 2 r_max apart, and no
// closer than (2 - max_overlap) r_min while the overlap guard stops the run; the centres within
// reach are then at most those of discs of radius half that distance close-packed in the circle
// (pi / (2 sqrt 3) of its area). With the guard off (on_trip: warn) every other disc can touch.
double disc_partners_bound(const Scene& s, double n, double r_min, double r_max) {
  const double others = std::max(n - 1, 0.0);
  const double closest = (2 - s.guards.max_overlap) * r_min;
  if (s.guards.on_trip != GuardAction::stop || !(closest > 0.05 * r_min)) return others;
  const double ratio = (2 * r_max + closest / 2) / (closest / 2);
  return std::min(0.9069 * ratio * ratio - 1, others);
}

// Bed discs a disc can touch: their centres lie on y = 0 at least 2 R_S apart, within r_max + R_S
// of the disc's x; the flat wall is one contact.
double bed_partners_bound(const Scene& s, double bed, double r_max) {
  if (s.bed.type == BedType::flat) return 1;
  if (bed <= 0) return 0;
  const double R_S = s.bed.radius_ratio * s.particles.radius;
  return std::min(std::floor((r_max + R_S) / R_S) + 1, bed);
}

// The contact list of every written frame (observe/coarse_grain_record.cpp ContactRecorder): per
// frame step, time, count and offset, per contact three int32 and seven doubles; each disc pair
// is one row.
double contact_output_bytes(const Scene& s, double n, double bed, double r_min, double r_max) {
  const double frames = frames_every(s, s.contacts.interval);
  if (frames <= 0) return 0;
  const double per_frame = n * (disc_partners_bound(s, n, r_min, r_max) / 2 + bed_partners_bound(s, bed, r_max));
  const double rows = frames * std::ceil(per_frame);
  return 4 * plain_series(frames, 8) + 3 * plain_series(rows, 4) + 7 * plain_series(rows, 8);
}

double checkpoint_bytes(const Scene& s, double n) {
  const bool gear = s.integration.integrator == IntegratorKind::gear_3_16 ||
                    s.integration.integrator == IntegratorKind::gear_3_20;
  const double arrays = kCheckpointArrays + (gear ? kGearCheckpointArrays : 0);
  return kCheckpointSlots * (arrays * n * 8 + 64 * 8);  // and a few dozen scalars
}

double metadata_bytes(const Scene& s) {
  const double resolved = kResolvedSceneBytes + static_cast<double>(s.initial.file.size());
  return kDatasets * kDatasetOverhead + kMaxSceneBytes + kMaxOverrideBytes + kResolvedCopies * resolved;
}

}  // namespace

MemoryNeed memory_need(const Scene& s, double flow_discs, double bed_discs) {
  MemoryNeed need;
  need.flow_discs = flow_discs;
  need.bed_discs = bed_discs;
  const bool gear = s.integration.integrator == IntegratorKind::gear_3_16 ||
                    s.integration.integrator == IntegratorKind::gear_3_20;
  need.per_flow_disc = kDiscBytes + (gear ? kGearBytes : 0) +
                       (s.initial.kind == InitialKind::file ? kFileStartBytes : 0) +
                       (s.clusters.interval > 0
                            ? kClusterDiscBytes + kClusterPairBytes * cluster_pairs_per_disc(s, flow_discs)
                            : 0) +
                       contact_buffer_bytes_per_disc(s);
  need.per_bed_disc = kBedDiscBytes;
  need.fixed = kProcessBytes + profile_bytes(s) + kink_bytes(s) + steady_bytes(s) + cg_bytes(s);
  return need;
}

void check_bed_fits(const Scene& s, double budget) {
  check_fixed_fits(s, budget);
  const double bed = bed_disc_bound(s);
  const MemoryNeed need = memory_need(s, 0, bed);
  if (need.total() <= budget) return;
  const double discs_fit = std::floor(std::max(budget - need.fixed, 0.0) / need.per_bed_disc);
  const double length_fit = std::max(discs_fit - 2, 0.0) * 2 * s.bed.radius_ratio;
  too_large("chute.length_R",
            "chute.length_R = " + brief(s.chute.length_R) + ": the " + to_string(s.bed.type) + " bed needs up to " +
                count_text(bed) + " discs of R_S = " + brief(s.bed.radius_ratio * s.particles.radius) + " m, " +
                brief_bytes(need.total()) + " at the run's peak (" + brief(need.per_bed_disc) + " B per bed disc); " +
                physical_text(budget) + ", enough for at most " + count_text(discs_fit) + " bed discs: chute.length_R <= " +
                brief(length_fit) + " with this bed.radius_ratio");
}

void check_discs_fit(const Scene& s, double flow_discs, const std::string& key, const std::string& what,
                     double budget) {
  const double bed = bed_disc_bound(s);
  const MemoryNeed need = memory_need(s, flow_discs, bed);
  if (need.total() <= budget) return;
  const double room = std::max(budget - need.fixed - bed * need.per_bed_disc, 0.0);
  const double discs_fit = std::floor(room / need.per_flow_disc);
  std::string message = what + ": " + count_text(flow_discs) + " discs need " + brief_bytes(need.total()) +
                        " at the run's peak (" + brief(need.per_flow_disc) + " B per disc with " +
                        to_string(s.integration.integrator);
  if (s.clusters.interval > 0) message += " and cluster tracking";
  if (contact_buffer_bytes_per_disc(s) > 0) message += " and the contact list";
  if (bed > 0) message += ", and " + brief(need.per_bed_disc) + " B per bed disc for up to " + count_text(bed) + " bed discs";
  message += "); " + physical_text(budget) + ", enough for at most " + count_text(discs_fit) + " discs here";
  too_large(key, message);
}

double output_bytes_bound(const Scene& s, double n, double bed, double radius_min, double radius_max) {
  return trajectory_bytes(s, n) + energy_bytes(s) + profile_output_bytes(s) + cluster_output_bytes(s, n) +
         cg_output_bytes(s) + contact_output_bytes(s, n, bed, radius_min, radius_max) +
         checkpoint_bytes(s, n) + kLastGoodDoubles * 8 * n + kStaticFlowDoubles * 8 * n + kStaticBedDoubles * 8 * bed +
         metadata_bytes(s);
}

}  // namespace chute
