#include "kernel/neighbour_list.hpp"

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

void NeighbourList::build(const Discs& d, const BedDiscs& bed, double length) {
  const std::size_t n = d.size();
  const double cutoff = reach_ + skin_;
  cells_.build(d, bed, length, cutoff);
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
  // Two passes over the candidates. The first counts the near flow pairs of each disc i, so
  // that the second puts every pair straight into its place in the list sorted by i (a
  // counting sort: no sort pass, and the list allocated once at its exact size; growing it by
  // push_back would hold up to 1.5 lists during a reallocation).
  std::vector<std::uint32_t> start(n + 1, 0);
  std::size_t far_count = 0, bed_count = 0;
  auto near = [&](std::uint32_t i, std::uint32_t j) { return j - i <= max_lag_; };
  visit_kept([&](std::uint32_t i, std::uint32_t j) {
    if (j >= n) ++bed_count;
    else if (near(i, j)) ++start[i + 1];
    else ++far_count;
  });
  for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  std::vector<CandidatePair>().swap(pairs_);
  std::vector<CandidatePair>().swap(far_pairs_);
  std::vector<CandidatePair>().swap(bed_pairs_);
  pairs_.resize(start[n]);
  far_pairs_.reserve(far_count);
  bed_pairs_.reserve(bed_count);
  lag_ = 0;
  visit_kept([&](std::uint32_t i, std::uint32_t j) {
    if (j >= n) {
      bed_pairs_.push_back({i, static_cast<std::uint32_t>(j - n)});
    } else if (near(i, j)) {
      pairs_[start[i]++] = {i, j};
      lag_ = std::max(lag_, j - i);
    } else {
      far_pairs_.push_back({i, j});
    }
  });
  // Few (the discs on the bed, the pairs across the seam): a plain sort by (i, j).
  for (auto* few : {&far_pairs_, &bed_pairs_})
    std::sort(few->begin(), few->end(), [](const CandidatePair& p, const CandidatePair& q) {
      return p.i < q.i || (p.i == q.i && p.j < q.j);
    });
  occupied_cells_ = cells_.occupied_cells();
  cells_ = CellList{};  // freed before the copies below: its 16 B per disc and 24 B per cell are
                        // not needed until the next build
  x0_ = d.x;
  y0_ = d.y;
  ++builds_;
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
