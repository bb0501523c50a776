#include "neighbour_list.hpp"

#include <algorithm>
#include <cmath>

namespace chute {

bool NeighbourList::moved_too_far(const Discs& d, double length) const {
  if (x0_.size() != d.size()) return true;
  const double limit_sq = 0.25 * skin_ * skin_;
  bool far = false;
  for (std::size_t i = 0; i < d.size(); ++i) far |= moved_beyond(d.x[i], d.y[i], x0_[i], y0_[i], length, limit_sq);
  return far;
}

namespace {
// Sorts by (i, j): as one 64-bit key, in place (no second copy of the list at the peak).
void sort_by_first_disc(std::vector<CandidatePair>& pairs) {
  std::sort(pairs.begin(), pairs.end(), [](const CandidatePair& a, const CandidatePair& b) {
    return (static_cast<std::uint64_t>(a.i) << 32 | a.j) < (static_cast<std::uint64_t>(b.i) << 32 | b.j);
  });
}
}  // namespace

void NeighbourList::build(const Discs& d, const BedDiscs& bed, double length) {
  const std::size_t n = d.size();
  const double cutoff = reach_ + skin_;
  cells_.build(d, bed, length, cutoff);
  // Two passes over the candidates, counting then filling, so each list is allocated once at
  // its exact size: growing by push_back would hold up to 1.5 lists during a reallocation and
  // keep up to twice the list afterwards.
  std::size_t flow_count = 0, bed_count = 0;
  auto visit_kept = [&](auto&& keep) {
    cells_.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
      std::uint32_t i = std::min(a, b), j = std::max(a, b);  // a bed disc (index >= n) is always j
      double xj, yj, rj;
      if (j < n) {
        xj = d.x[j], yj = d.y[j], rj = d.radius[j];
      } else {
        xj = bed.x[j - n], yj = bed.y[j - n], rj = bed.radius[j - n];
      }
      const double dx = minimum_image(d.x[i] - xj, length), dy = d.y[i] - yj;
      const double within = scale_ * (d.radius[i] + rj) + skin_;
      if (dx * dx + dy * dy < within * within || !std::isfinite(dx + dy)) keep(i, j);
    });
  };
  visit_kept([&](std::uint32_t, std::uint32_t j) { ++(j < n ? flow_count : bed_count); });
  pairs_.clear();
  bed_pairs_.clear();
  if (pairs_.capacity() < flow_count || pairs_.capacity() > 2 * flow_count + 64)
    std::vector<CandidatePair>().swap(pairs_), pairs_.reserve(flow_count);
  if (bed_pairs_.capacity() < bed_count || bed_pairs_.capacity() > 2 * bed_count + 64)
    std::vector<CandidatePair>().swap(bed_pairs_), bed_pairs_.reserve(bed_count);
  visit_kept([&](std::uint32_t i, std::uint32_t j) {
    if (j < n) pairs_.push_back({i, j});
    else bed_pairs_.push_back({i, static_cast<std::uint32_t>(j - n)});
  });
  sort_by_first_disc(pairs_);
  sort_by_first_disc(bed_pairs_);
  x0_ = d.x;
  y0_ = d.y;
  ++builds_;
  occupied_cells_ = cells_.occupied_cells();
  cells_ = CellList{};  // its 16 B per disc and 24 B per cell are not needed until the next build
}

void NeighbourList::rebuild_at(const Discs& d, const std::vector<double>& x0, const std::vector<double>& y0,
                               const BedDiscs& bed, double length) {
  Discs at = d;
  at.x = x0;
  at.y = y0;
  build(at, bed, length);
}

bool NeighbourList::update(const Discs& d, const BedDiscs& bed, double length) {
  if (!moved_too_far(d, length)) return false;
  build(d, bed, length);
  return true;
}

}  // namespace chute
