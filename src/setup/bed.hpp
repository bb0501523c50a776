#pragma once
#include <cstdint>

#include "core/discs.hpp"
#include "core/scene.hpp"

namespace chute {

struct Chute {
  double length = 0;  // fitted periodic length L, m
  BedDiscs bed;       // empty for flat and none
};

// Paper §2 and §3.1: bed discs of radius R_S on y = 0; the chute length L0 is fitted to
// L in [L0, L0 + R_S) so the first bed disc at x = 0 reappears at x = L without overlapping.
Chute build_chute(const Scene& scene);

// Largest spacing of the rough bed (paper §2): 2 sqrt(R R_S + R_S^2).
double rough_bed_max_spacing(double R, double R_S);

}  // namespace chute
