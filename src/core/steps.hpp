#pragma once
// Step arithmetic shared by the run loop and the observers.

#include <limits>

namespace chute {

// The first step after `step` that is a multiple of `interval` (max long: never, for interval 0).
constexpr long next_multiple(long step, long interval) {
  return interval > 0 ? (step / interval + 1) * interval : std::numeric_limits<long>::max();
}

}  // namespace chute
