#pragma once
// Particle state as structure of arrays: the hot loops stream through each array.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace chute {

struct Discs {
  std::vector<double> x, y;       // x wrapped into [0, L) between steps
  std::vector<std::int32_t> image;  // periodic image count: unwrapped x = x + image * L
  std::vector<double> vx, vy, omega;  // omega counter-clockwise positive
  std::vector<double> radius, mass, inertia;
  std::vector<double> fx, fy, torque;  // filled by the force evaluation

  std::size_t size() const { return x.size(); }
  void resize(std::size_t n) {
    for (auto* v : {&x, &y, &vx, &vy, &omega, &radius, &mass, &inertia, &fx, &fy, &torque})
      v->assign(n, 0.0);
    image.assign(n, 0);
  }
};

// Raw pointers to the arrays of a Discs, for the hot loops. Held in locals they stay in
// registers; read through the vectors, they would be reloaded after every store, since as far
// as the compiler knows a store could change a vector's data pointer.
struct DiscPointers {
  double *x, *y, *vx, *vy, *omega, *fx, *fy, *torque;
  const double *radius, *mass, *inertia;
  std::int32_t* image;
  explicit DiscPointers(Discs& d)
      : x(d.x.data()), y(d.y.data()), vx(d.vx.data()), vy(d.vy.data()), omega(d.omega.data()), fx(d.fx.data()),
        fy(d.fy.data()), torque(d.torque.data()), radius(d.radius.data()), mass(d.mass.data()),
        inertia(d.inertia.data()), image(d.image.data()) {}
};

// A material property (mass, moment of inertia, radius) as the hot loops read it: per disc, or
// as the one value that every disc has (ChuteForces::uniform_discs). The loops take either type,
// so with the shared value they neither stream the array from memory nor divide by it per disc
// (the division by a loop constant is hoisted). Both read the same value: the same bits.
struct PerDisc {
  const double* values;
  [[gnu::always_inline]] double operator()(std::size_t i) const { return values[i]; }
};
struct SharedByAll {
  double value;
  [[gnu::always_inline]] double operator()(std::size_t) const { return value; }
};

// Per-disc state kept interleaved (Gear's scaled derivatives): disc i is lane i % kLanes of
// group i / kLanes, and a group holds each of its arrays' kLanes values side by side, so that a
// pass over the discs streams one array for all of them instead of one per array (13 for
// Gear). The pass goes group by group and hands prepare a DiscLane, so that the lanes of a
// group are one vector (docs/reports/performance.md has what it saves).
inline constexpr std::size_t kLanes = 8;
struct DiscLane {
  std::size_t i, group, lane;  // i == group * kLanes + lane
};
inline DiscLane lane_of(std::size_t i) { return {i, i / kLanes, i % kLanes}; }

// An array that an integrator's prepare(disc) reads and writes besides the discs' (Gear's
// groups), for the force pass to prefetch: disc i's values start bytes_per_disc * i bytes in
// when i is a multiple of kLanes.
struct PreparedStream {
  const void* first;
  std::size_t bytes_per_disc;
};

// The fewest discs for which --threads runs the pass, the pair loop and the neighbour-list
// builds on several threads: below it a step is too short for threads to gain what their
// synchronisation costs (400 discs: 2 threads ran at a third of one's speed).
inline constexpr std::size_t kThreadedFromDiscs = 10000;

// Arrays an integrator's pass over the discs fills with the velocities the pair loop is to read
// instead of the discs' own (ChuteForces::predicted_velocity_arrays); null when there are none.
struct VelocityArrays {
  double* vx = nullptr;
  double* vy = nullptr;
  double* omega = nullptr;
};

// One of the interleaved arrays, read-only: element i is at
// first_group[(i / kLanes) * group_stride + i % kLanes].
struct InterleavedView {
  const double* first_group = nullptr;
  std::size_t group_stride = 0, count = 0;
  double operator[](std::size_t i) const { return first_group[(i / kLanes) * group_stride + i % kLanes]; }
};

// One per-disc array of an integrator's internal state, by name (checkpoints, engine.hpp).
// A named per-disc array: owned `values`, or (for writing a checkpoint without copying the
// state) a view of an array that outlives it: `view` (contiguous doubles), `int32_view` (the
// images, stored as doubles, which hold them exactly) or `interleaved`. data() is the
// contiguous doubles, empty for the other two; copy_out() reads any of them.
struct NamedArray {
  std::string name;
  std::vector<double> values;
  std::span<const double> view = {};
  std::span<const std::int32_t> int32_view = {};
  InterleavedView interleaved = {};
  std::span<const double> data() const { return values.empty() ? view : std::span<const double>(values); }
  bool is_int32() const { return !int32_view.empty(); }
  bool is_interleaved() const { return interleaved.count > 0; }
  bool is_contiguous() const { return !is_int32() && !is_interleaved(); }
  std::size_t size() const {
    return is_int32() ? int32_view.size() : is_interleaved() ? interleaved.count : data().size();
  }
  // Elements [first, first + count) as doubles into out.
  void copy_out(std::size_t first, std::size_t count, double* out) const {
    if (is_int32())
      for (std::size_t k = 0; k < count; ++k) out[k] = int32_view[first + k];
    else if (is_interleaved())
      for (std::size_t k = 0; k < count; ++k) out[k] = interleaved[first + k];
    else
      for (std::size_t k = 0; k < count; ++k) out[k] = data()[first + k];
  }
};

// Fixed bed discs (never integrated).
struct BedDiscs {
  std::vector<double> x, y, radius;
  std::size_t size() const { return x.size(); }
};

// Brings x back into [0, L) and counts the images crossed (exact for |x| < 2^52 L).
inline void wrap_periodic(double& x, std::int32_t& image, double length) {
  if (x >= 0 && x < length) return;
  const double shift = std::floor(x / length);
  x -= shift * length;
  if (x >= length) x -= length, image += 1;  // round-off at the upper edge
  if (x < 0) x = 0;
  image += static_cast<std::int32_t>(shift);
}

// wrap_periodic for an x within one length of [0, L) (a disc that moved less than L since it
// was last wrapped), with the same results, but as selects instead of branches so that a loop
// over the discs vectorises. False if x is still outside [0, L): then wrap_periodic must follow.
[[gnu::always_inline]] inline bool wrap_once(double& x, std::int32_t& image, double length) {
  const double shifted = x < 0 ? x + length : (x >= length ? x - length : x);
  const std::int32_t images = x < 0 ? -1 : (x >= length ? 1 : 0);
  // x + L rounded up to L (x was a hair below 0): one more shift, as wrap_periodic makes.
  const double w = shifted >= length ? shifted - length : shifted;
  image += images + (shifted >= length ? 1 : 0);
  x = w;
  return (w >= 0) & (w < length);
}

// Minimum-image separation along the periodic axis.
inline double minimum_image(double dx, double length) {
  return dx - length * std::nearbyint(dx / length);
}

}  // namespace chute
