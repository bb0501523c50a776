#pragma once
// What a chute can hold: a pile resting close-packed under the normal component of gravity
// presses its bottom discs into each other; beyond the overlap guard it cannot rest there at all
// (paper section 3.1's start, Hertz's law of eq. 4).

#include <cstddef>
#include <string>

#include "core/scene.hpp"

namespace chute {

// The normal component of gravity the pile rests under, m/s^2 (0 without gravity).
double normal_gravity(const Scene& scene);

// Overlap (in R) of the bottom contacts of a pile of `discs` discs resting close-packed on a
// chute of length `length` under the normal component of gravity: each disc rests on two below
// at +-30 degrees, so a contact in the bottom row carries rows M g_n / sqrt(3) (Hertz law).
double weight_overlap_ratio(double discs, double length, const Scene& scene);

// The most discs such a pile can hold with its bottom overlap at `limit` R (infinite without
// a normal gravity component or without a bed to rest on).
double discs_within_weight_overlap(double limit, double length, const Scene& scene);

// Throws SceneError naming `key` when `n` discs would rest on the chute of length L with their
// bottom overlap beyond guards.max_overlap; `count_text` says where the count came from.
void check_pile_fits(const Scene& scene, double L, std::size_t n, const std::string& key, const std::string& count_text);

}  // namespace chute
