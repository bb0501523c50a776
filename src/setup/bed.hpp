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
// Throws SceneError before allocating when the length is not finite or the bed would not fit
// in memory (setup/budget.hpp).
Chute build_chute(const Scene& scene);

// The bed's disc count and the fitted length L, walked exactly as build_chute walks them (the
// same arithmetic and random draws) but without storing a disc: what `check` prints, at no
// memory per disc. Throws as build_chute does.
struct BedSize {
  long discs = 0;
  double length = 0;
};
BedSize measure_bed(const Scene& scene);

// The most bed discs the scene's bed can have (consecutive centres are at least 2 R_S apart),
// known without walking it; 0 for flat and none.
double bed_disc_bound(const Scene& scene);

// The requested length L0 = chute.length_R * R in m; throws SceneError when it is not finite.
double requested_length(const Scene& scene);

// Largest spacing of the rough bed (paper §2): 2 sqrt(R R_S + R_S^2).
double rough_bed_max_spacing(double R, double R_S);

}  // namespace chute
