#include "observe/regime.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

namespace chute {

namespace {

struct Moments {
  double n = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0;
  Moments operator-(const Moments& o) const { return {n - o.n, x - o.x, y - o.y, xx - o.xx, xy - o.xy, yy - o.yy}; }
};

struct LineFit {
  double slope = 0, sse = 0;
};

LineFit fit_line(const Moments& m) {
  const double var_x = m.xx - m.x * m.x / m.n;
  const double cov = m.xy - m.x * m.y / m.n;
  const double var_y = m.yy - m.y * m.y / m.n;
  if (var_x <= 0) return {0, std::max(0.0, var_y)};
  return {cov / var_x, std::max(0.0, var_y - cov * cov / var_x)};
}

// Least-squares parabola through (x, y); returns the residual sum of squares. The normal
// equations of the three coefficients are solved by Eigen's fully pivoted LU.
double parabola_sse(const std::vector<double>& x, const std::vector<double>& y) {
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d moments = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < x.size(); ++k) {
    const Eigen::Vector3d powers(1.0, x[k], x[k] * x[k]);
    normal += powers * powers.transpose();
    moments += powers * y[k];
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(normal);
  if (!lu.isInvertible()) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d c = lu.solve(moments);
  double sse = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double e = y[k] - (c[0] + c[1] * x[k] + c[2] * x[k] * x[k]);
    sse += e * e;
  }
  return sse;
}

}  // namespace

KinkResult detect_kink(const std::vector<double>& time, const std::vector<double>& energy, const KinkCriteria& c) {
  KinkResult out;
  std::vector<double> x, y;
  std::vector<std::size_t> index;
  for (std::size_t k = 0; k < time.size() && k < energy.size(); ++k) {
    if (time[k] < c.after_time || !std::isfinite(energy[k])) continue;
    x.push_back(time[k]);
    y.push_back(energy[k]);
    index.push_back(k);
  }
  const std::size_t n = x.size();
  if (n < 2 * c.min_segment + 1 || n < 4) return out;
  // Centre and scale both axes so the moment sums keep their precision.
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < n; ++k) mx += x[k], my += y[k];
  mx /= static_cast<double>(n), my /= static_cast<double>(n);
  double sx = 0, sy = 0;
  for (std::size_t k = 0; k < n; ++k) sx = std::max(sx, std::abs(x[k] - mx)), sy = std::max(sy, std::abs(y[k] - my));
  if (sx == 0) return out;
  if (sy == 0) sy = 1;
  for (std::size_t k = 0; k < n; ++k) x[k] = (x[k] - mx) / sx, y[k] = (y[k] - my) / sy;

  std::vector<Moments> prefix(n + 1);
  for (std::size_t k = 0; k < n; ++k) {
    const Moments& p = prefix[k];
    prefix[k + 1] = {p.n + 1, p.x + x[k], p.y + y[k], p.xx + x[k] * x[k], p.xy + x[k] * y[k], p.yy + y[k] * y[k]};
  }
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_k = 0;
  LineFit best_before, best_after;
  for (std::size_t k = c.min_segment; k + c.min_segment <= n; ++k) {
    const LineFit before = fit_line(prefix[k] - prefix[0]);
    const LineFit after = fit_line(prefix[n] - prefix[k]);
    if (before.sse + after.sse < best) {
      best = before.sse + after.sse;
      best_k = k;
      best_before = before;
      best_after = after;
    }
  }
  const double parabola = parabola_sse(x, y);
  out.index = index[best_k];
  out.time = time[out.index];
  out.slope_before = best_before.slope * sy / sx;
  out.slope_after = best_after.slope * sy / sx;
  out.sharpness = best > 0 ? parabola / best : std::numeric_limits<double>::infinity();
  // The paper's kink joins two rising parts (fig. 3); a decay turning into a rise (the end of
  // the landing) is not one.
  const bool steepens = out.slope_before > 0 && out.slope_after >= c.min_slope_ratio * out.slope_before;
  out.detected = steepens && out.sharpness >= c.min_sharpness;
  return out;
}

bool SteadyStateDetector::add(double time, double energy) {
  if (reached_) return true;
  samples_.emplace_back(time, energy);
  // Keep one sample at or before the start of the two windows: it proves they are both full.
  const double start = time - 2.0 * window_ * (1 + 1e-12);
  while (samples_.size() > 1 && samples_[1].first <= start) samples_.pop_front();
  if (samples_.front().first > start) return false;
  double sum1 = 0, sum2 = 0;
  long n1 = 0, n2 = 0;
  for (const auto& [t, e] : samples_) {
    if (t <= start) continue;
    if (t > time - window_) sum2 += e, ++n2;
    else sum1 += e, ++n1;
  }
  if (n1 == 0 || n2 == 0) return false;
  const double m1 = sum1 / static_cast<double>(n1), m2 = sum2 / static_cast<double>(n2);
  last_change_ = m2 != 0 ? std::abs(m2 - m1) / std::abs(m2) : (m1 == 0 ? 0.0 : INFINITY);
  // Steady only once the criterion has held at every sample for one more window: a decaying
  // flow can pass it once by chance on its way to rest.
  if (last_change_ > tolerance_) {
    holding_since_ = NAN;
    return false;
  }
  if (std::isnan(holding_since_)) holding_since_ = time;
  if (time - holding_since_ >= window_ * (1 - 1e-12)) {
    reached_ = true;
    reached_time_ = time;
  }
  return reached_;
}

}  // namespace chute
