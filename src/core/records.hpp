#pragma once
// What a run hands its writer at every sample: the energy ledger and a trajectory frame.

#include <cstddef>
#include <cstdint>

namespace chute {

// The energy bookkeeping of docs/model.md#energy-bookkeeping: T + T_r + E_el + U + dissipated
// is conserved by the exact dynamics, so the drift of total() measures the integration error.
struct EnergySample {
  long step = 0;
  double time = 0;
  double kinetic_translational = 0;
  double kinetic_rotational = 0;
  double elastic = 0;
  double potential_gravity = 0;  // -sum M g.x on unwrapped positions
  double dissipated_normal = 0;  // cumulative
  double dissipated_tangential = 0;
  double total() const {
    return kinetic_translational + kinetic_rotational + elastic + potential_gravity +
           dissipated_normal + dissipated_tangential;
  }
};

// One trajectory frame; pointers are valid for the duration of the append call. n entries each.
struct FrameView {
  long step = 0;
  double time = 0;
  std::size_t n = 0;
  const double* x = nullptr;   // wrapped into [0, L)
  const double* y = nullptr;
  const std::int32_t* image = nullptr;  // periodic image count in x: unwrapped = x + image * L
  const double* vx = nullptr;
  const double* vy = nullptr;
  const double* omega = nullptr;
};

}  // namespace chute
