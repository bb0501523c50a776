#include "observe/profiles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace chute {

namespace {
// Area of the part of a disc of radius r below the line at signed distance h from its centre:
// r^2 asin(h/r) + h sqrt(r^2 - h^2) + pi r^2 / 2, from 0 at h = -r to pi r^2 at h = r.
double area_below(double r, double h) {
  if (h <= -r) return 0.0;
  if (h >= r) return M_PI * r * r;
  return r * r * std::asin(h / r) + h * std::sqrt(r * r - h * h) + 0.5 * M_PI * r * r;
}
}  // namespace

double disc_slab_area(double r, double yc, double y0, double y1) {
  if (y1 <= y0) return 0.0;
  return std::max(0.0, area_below(r, y1 - yc) - area_below(r, y0 - yc));
}

ProfileAccumulator::ProfileAccumulator(double bin_width, long bins, double chute_length)
    : width_(bin_width), bins_(bins), length_(chute_length) {
  reset();
}

void ProfileAccumulator::reset() {
  const auto n = static_cast<std::size_t>(bins_);
  sums_ = {};
  for (auto* v : {&sums_.covered_area, &sums_.count, &sums_.vx, &sums_.vy, &sums_.vx2, &sums_.vy2,
                  &sums_.cluster_members})
    v->assign(n, 0.0);
}

std::vector<double> ProfileAccumulator::bin_edges() const {
  std::vector<double> edges(static_cast<std::size_t>(bins_) + 1);
  for (std::size_t k = 0; k < edges.size(); ++k) edges[k] = static_cast<double>(k) * width_;
  return edges;
}

void ProfileAccumulator::add(const Discs& d, long step, double time, const std::vector<std::uint8_t>& in_cluster) {
  if (sums_.samples == 0) sums_.first_step = step, sums_.first_time = time;
  sums_.last_step = step;
  sums_.last_time = time;
  ++sums_.samples;
  const double top = width_ * static_cast<double>(bins_);
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double y = d.y[i], r = d.radius[i];
    if (!std::isfinite(y)) continue;
    // Area: every bin the disc reaches into.
    const long lo = std::max(0L, static_cast<long>(std::floor((y - r) / width_)));
    const long hi = std::min(bins_ - 1, static_cast<long>(std::floor((y + r) / width_)));
    for (long k = lo; k <= hi; ++k) {
      const double y0 = static_cast<double>(k) * width_;
      sums_.covered_area[static_cast<std::size_t>(k)] += disc_slab_area(r, y, y0, y0 + width_);
    }
    // Centre-based quantities: the bin holding the centre.
    if (y < 0) continue;
    if (y >= top) {
      ++sums_.above_top;
      continue;
    }
    const auto k = static_cast<std::size_t>(y / width_);
    sums_.count[k] += 1;
    sums_.vx[k] += d.vx[i];
    sums_.vy[k] += d.vy[i];
    sums_.vx2[k] += d.vx[i] * d.vx[i];
    sums_.vy2[k] += d.vy[i] * d.vy[i];
    if (!in_cluster.empty() && in_cluster[i]) sums_.cluster_members[k] += 1;
  }
}

ProfileMeans ProfileAccumulator::means() const {
  const auto n = static_cast<std::size_t>(bins_);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double samples = static_cast<double>(std::max(1L, sums_.samples));
  const double slab_area = length_ * width_;
  ProfileMeans m;
  for (auto* v : {&m.area_fraction, &m.number_density, &m.mean_count, &m.velocity_x, &m.velocity_y,
                  &m.temperature, &m.cluster_density})
    v->assign(n, nan);
  for (std::size_t k = 0; k < n; ++k) {
    m.area_fraction[k] = sums_.covered_area[k] / (samples * slab_area);
    m.number_density[k] = sums_.count[k] / (samples * slab_area);
    m.mean_count[k] = sums_.count[k] / samples;
    const double c = sums_.count[k];
    if (c == 0) continue;
    const double mx = sums_.vx[k] / c, my = sums_.vy[k] / c;
    m.velocity_x[k] = mx;
    m.velocity_y[k] = my;
    // Granular temperature per unit mass in 2D: half the summed variances of the components.
    m.temperature[k] = 0.5 * (std::max(0.0, sums_.vx2[k] / c - mx * mx) + std::max(0.0, sums_.vy2[k] / c - my * my));
    m.cluster_density[k] = sums_.cluster_members[k] / c;
  }
  return m;
}

}  // namespace chute
