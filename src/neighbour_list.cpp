#include "neighbour_list.hpp"

#include <cmath>

namespace chute {

bool NeighbourList::moved_too_far(const Discs& d, double length) const {
  if (x0_.size() != d.size()) return true;
  const double limit_sq = 0.25 * skin_ * skin_;
  const double half = 0.5 * length;
  bool far = false;
  for (std::size_t i = 0; i < d.size(); ++i) {
    double dx = d.x[i] - x0_[i];
    dx = dx > half ? dx - length : (dx < -half ? dx + length : dx);  // wrapped x: |dx| < L
    const double dy = d.y[i] - y0_[i];
    far |= !(dx * dx + dy * dy <= limit_sq);  // NaN counts as far: the guards then see it
  }
  return far;
}

void NeighbourList::build(const Discs& d, const BedDiscs& bed, double length) {
  const std::size_t n = d.size();
  const double cutoff = reach_ + skin_;
  cells_.build(d, bed, length, cutoff);
  pairs_.clear();
  cells_.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    std::uint32_t i = a, j = b;
    if (i >= n) std::swap(i, j);  // a bed disc is always j
    double xj, yj, rj;
    if (j < n) {
      xj = d.x[j], yj = d.y[j], rj = d.radius[j];
    } else {
      xj = bed.x[j - n], yj = bed.y[j - n], rj = bed.radius[j - n];
    }
    const double dx = minimum_image(d.x[i] - xj, length), dy = d.y[i] - yj;
    const double keep = scale_ * (d.radius[i] + rj) + skin_;
    if (dx * dx + dy * dy < keep * keep || !std::isfinite(dx + dy)) pairs_.push_back({i, j});
  });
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
