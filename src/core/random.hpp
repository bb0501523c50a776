#pragma once
// Reproducible random numbers: the same seed gives the same scene on every platform
// (std::uniform_real_distribution is implementation-defined, so it is not used).

#include <cstdint>
#include <random>

namespace chute {

class Random {
 public:
  // `stream` separates independent uses of one scene seed (bed, lattice, ...).
  Random(std::uint64_t seed, std::uint64_t stream) : engine_(mix(seed, stream)) {}
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }

 private:
  static std::uint64_t mix(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);  // splitmix64 finaliser
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::mt19937_64 engine_;
};

enum RandomStream : std::uint64_t { kStreamRoughBed = 1, kStreamLattice = 2 };

}  // namespace chute
