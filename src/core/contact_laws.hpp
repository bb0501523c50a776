#pragma once
// The registration of the contact laws: every normal law a scene can name
// (contact.normal_law), each with how a scene's resolved constants make it. The scene loader
// takes the names from this list and the engine builds a kernel for every law listed here with
// every tangential part and integrator (src/run/engine.cpp). A new normal law is a value type
// like LinearNormal (core/contact_law.hpp) and one entry here (ARCHITECTURE.md).

#include <array>
#include <cmath>
#include <string_view>

#include "core/contact_law.hpp"
#include "core/normal_collision.hpp"
#include "core/scene.hpp"

namespace chute {

template <class... Laws>
struct NormalLawList {
  static constexpr std::array<std::string_view, sizeof...(Laws)> names = {Laws::scene_name...};
};

using RegisteredNormalLaws = NormalLawList<HertzNormal, LinearNormal, TsujiHertzNormal>;

// The law a scene's resolved constants and effects give (the loader has resolved k_N, gamma_N
// and alpha from restitution and contact_time where the scene gave those).
inline HertzNormal normal_law_of(const Scene& s, HertzNormal) {
  return {s.contact.k_N, s.effects.normal_damping ? s.contact.gamma_N : 0.0, s.effects.clamp_normal_force};
}
inline LinearNormal normal_law_of(const Scene& s, LinearNormal) {
  return {s.contact.k_N, s.effects.normal_damping ? s.contact.gamma_N : 0.0, s.effects.clamp_normal_force};
}
inline TsujiHertzNormal normal_law_of(const Scene& s, TsujiHertzNormal) {
  return {s.contact.k_N, s.effects.normal_damping ? s.contact.alpha : 0.0, s.effects.clamp_normal_force};
}

inline NormalFamily normal_family_of(const Scene& s) {
  if (s.contact.normal_law == LinearNormal::scene_name) return NormalFamily::linear;
  if (s.contact.normal_law == TsujiHertzNormal::scene_name) return NormalFamily::hertz_tsuji;
  return NormalFamily::hertz;
}

// The damping argument of collision() (core/normal_collision.hpp) for the scene's law.
inline double normal_damping_of(const Scene& s) {
  if (!s.effects.normal_damping) return 0.0;
  return normal_family_of(s) == NormalFamily::hertz_tsuji ? s.contact.alpha : s.contact.gamma_N;
}

// The overlap at which the scene's elastic normal force is `force`, and back (the pile's weight
// estimates of setup/pile.cpp).
inline double elastic_overlap_at(const Scene& s, double force) {
  if (normal_family_of(s) == NormalFamily::linear) return force / s.contact.k_N;
  return std::pow(force / s.contact.k_N, 2.0 / 3.0);
}
inline double elastic_force_at(const Scene& s, double overlap) {
  if (normal_family_of(s) == NormalFamily::linear) return s.contact.k_N * overlap;
  return s.contact.k_N * std::pow(overlap, 1.5);
}

}  // namespace chute
