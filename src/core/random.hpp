#pragma once
// Reproducible random numbers: the same seed gives the same scene on every platform
// (std::uniform_real_distribution is implementation-defined, so it is not used).

#include <cmath>
#include <cstdint>
#include <random>

namespace chute {

class Random {
 public:
  // `stream` separates independent uses of one scene seed (bed, lattice, ...).
  Random(std::uint64_t seed, std::uint64_t stream) : engine_(mix(seed, stream)) {}
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
  // A standard normal variate by the Box-Muller transform, the pair's second value kept for the
  // next call (std::normal_distribution's algorithm is implementation-defined). 1 - u is in
  // (0, 1], so the logarithm is finite.
  double normal01() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double radius = std::sqrt(-2.0 * std::log(1.0 - uniform01()));
    const double angle = 2.0 * M_PI * uniform01();
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }
  // An integer in [0, n) (n >= 1), for shuffles: floor(n u) with u in [0, 1) is below n.
  std::uint64_t below(std::uint64_t n) {
    const auto k = static_cast<std::uint64_t>(static_cast<double>(n) * uniform01());
    return k < n ? k : n - 1;
  }

 private:
  static std::uint64_t mix(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);  // splitmix64 finaliser
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

// kStreamRadii is drawn from only when particles.radius is a distribution, so a scene of one
// disc size draws exactly what it drew before distributions existed.
enum RandomStream : std::uint64_t { kStreamRoughBed = 1, kStreamLattice = 2, kStreamRadii = 3 };

}  // namespace chute
