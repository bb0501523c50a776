#pragma once
// The registration of the contact laws: every normal law a scene can name
// (contact.normal_law). The scene loader takes the names from this list and the engine builds a
// kernel for every form of every law listed here with every friction law and integrator
// (src/run/engine.cpp). A new normal law is a header of its own with its forms and a family
// type like HertzNormalLaw (core/contact_law.hpp), and one entry here (ARCHITECTURE.md).

#include <array>
#include <string_view>

#include "core/contact_law.hpp"

namespace chute {

template <class... Families>
struct NormalLawList {
  static constexpr std::array<std::string_view, sizeof...(Families)> names = {Families::scene_name...};
};

using RegisteredNormalLaws = NormalLawList<HertzNormalLaw>;

}  // namespace chute
