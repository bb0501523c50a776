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

// effects.normal_damping_while: the share of the damping that acts while a contact opens.
inline double opening_share_of(const Scene& s) { return s.effects.damping_phase == DampingPhase::closing ? 0.0 : 1.0; }
template <class Normal>
Normal with_opening_share(Normal law, const Scene& s) {
  law.opening_share = opening_share_of(s);
  return law;
}

// The law a scene's resolved constants and effects give (the loader has resolved k_N, gamma_N
// and alpha from restitution and contact_time where the scene gave those).
inline HertzNormal normal_law_of(const Scene& s, HertzNormal) {
  return with_opening_share(
      HertzNormal{s.contact.k_N, s.effects.normal_damping ? s.contact.gamma_N : 0.0, s.effects.clamp_normal_force}, s);
}
inline LinearNormal normal_law_of(const Scene& s, LinearNormal) {
  return with_opening_share(
      LinearNormal{s.contact.k_N, s.effects.normal_damping ? s.contact.gamma_N : 0.0, s.effects.clamp_normal_force}, s);
}
inline TsujiHertzNormal normal_law_of(const Scene& s, TsujiHertzNormal) {
  return with_opening_share(
      TsujiHertzNormal{s.contact.k_N, s.effects.normal_damping ? s.contact.alpha : 0.0, s.effects.clamp_normal_force},
      s);
}

// The mass a fixed bed disc or the wall counts with in eq. 7 (bed.effective_mass), unless it
// counts as infinitely heavy (infinite_mass, M_eff = M_i).
inline double bed_disc_mass_of(const Scene& s) {
  return s.bed.effective_mass == BedEffectiveMass::half_flow_mass ? 0.5 * s.particles.mass : s.particles.mass;
}

// effects.slip_velocity and effects.coulomb_cap as the tangential part's numbers.
inline TangentialReading tangential_reading_of(const Scene& s) {
  return {s.effects.slip == SlipReading::as_printed ? -1.0 : 1.0,
          s.effects.coulomb_cap == CoulombCap::elastic_normal_force ? 1.0 : 0.0};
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
