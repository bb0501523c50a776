#pragma once
// The checksum of a checkpoint slot: a slot half overwritten when a run was killed fails it.

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>

#include "core/discs.hpp"
#include "io/run_writer.hpp"

namespace chute {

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
inline void add_values(Checksum& sum, const NamedArray& a) {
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

// A checkpoint's checksum in four parts, in this order: the step, each array (name, values),
// the scalars and warnings (and scene), the id of the run that wrote it. A reader can then add
// the arrays one at a time as it reads them.
inline void add_step(Checksum& sum, long step) {
  const std::int64_t value = step;
  sum.add(&value, sizeof value);
}
inline void add_array(Checksum& sum, const NamedArray& a) {
  sum.add(a.name);
  add_values(sum, a);
}
inline void add_contact_history(Checksum& sum, const CheckpointRecord& r) {
  if (!r.has_contact_history) return;
  sum.add(std::string("contact_history"));
  sum.add(r.contact_history.data(), r.contact_history.size() * sizeof(double));
}
inline void add_scalars_and_warnings(Checksum& sum, const CheckpointRecord& r) {
  for (const auto& [name, v] : r.scalars) {
    sum.add(name);
    sum.add(&v, sizeof v);
  }
  for (const std::string& w : r.warnings) sum.add(w);
  if (!r.scene_resolved_yaml.empty()) sum.add(r.scene_resolved_yaml);
}
// The run the slot belongs to (none in files written before runs had an id).
inline void add_run_id(Checksum& sum, const std::string& run_id) {
  if (!run_id.empty()) sum.add(run_id);
}

inline std::int64_t checksum_of(const CheckpointRecord& r, const std::string& run_id) {
  Checksum sum;
  add_step(sum, r.step);
  for (const NamedArray& a : r.arrays) add_array(sum, a);
  add_contact_history(sum, r);
  add_scalars_and_warnings(sum, r);
  add_run_id(sum, run_id);
  return sum.value();
}

// ----- extendible time series -------------------------------------------------------------------

}  // namespace chute
