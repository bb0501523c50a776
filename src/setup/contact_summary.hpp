#pragma once
// The contact law of a scene in both its forms, for `chute-sim check`: the constants the kernel
// uses (k_N, gamma_N or alpha, k_T, ...) and what they mean for a head-on collision (restitution
// e and contact time t_c of a flow pair and of a flow disc on the bed), so that a user sees what
// a set of constants does before running it (the paper's constants: e = 0, the pair never
// separates).

#include <string>

#include "core/scene.hpp"

namespace chute {

std::string format_contact_law(const Scene& scene);

}  // namespace chute
