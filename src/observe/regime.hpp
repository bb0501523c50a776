#pragma once
// Regime markers on the kinetic-energy series (paper section 3.2 and fig. 3; section 3.4 and
// fig. 17): the kink that separates the block-gliding (low energy) from the high-energy regime
// on the smooth bed, and saturation into a steady state. Pure functions of the series.

#include <cmath>
#include <cstddef>
#include <deque>
#include <vector>

namespace chute {

// The kink is a point where the growth rate of T(t) jumps. Test: the best two-segment line fit
// (break at t_k) against the best single parabola. A smooth acceleration (the rough bed's
// "roughly parabolic" curve) is fitted by the parabola as well as by two lines; a kink is not.
struct KinkResult {
  bool detected = false;
  std::size_t index = 0;      // sample index of the break (first sample of the second segment)
  double time = 0;            // s
  double slope_before = 0;    // J/s
  double slope_after = 0;     // J/s
  double sharpness = 0;       // residual of the parabola / residual of the two lines (>= ~1)
};

struct KinkCriteria {
  double after_time = 0;       // ignore samples before this (the initial fall and landing)
  double min_slope_ratio = 3;  // slope_after / slope_before must reach this
  double min_sharpness = 2;    // parabola residual / two-line residual must reach this
  std::size_t min_segment = 5; // samples on each side of the break
};

KinkResult detect_kink(const std::vector<double>& time, const std::vector<double>& energy, const KinkCriteria& c);

// Steady state: the mean of the last `window` seconds differs from the mean of the window
// before it by at most `tolerance` times the latest mean, at every sample for one further
// window (so reached at the earliest 3 windows after the start). Fed one sample at a time.
class SteadyStateDetector {
 public:
  SteadyStateDetector(double window, double tolerance) : window_(window), tolerance_(tolerance) {}
  // Returns true from the first sample at which the criterion holds (and stays latched).
  bool add(double time, double energy);
  bool reached() const { return reached_; }
  double reached_time() const { return reached_time_; }
  double last_change() const { return last_change_; }  // |m2 - m1| / m2 at the last evaluation

 private:
  double window_, tolerance_;
  std::deque<std::pair<double, double>> samples_;
  bool reached_ = false;
  double reached_time_ = 0;
  double last_change_ = 0;
  double holding_since_ = NAN;  // time the criterion started to hold without a break
};

}  // namespace chute
