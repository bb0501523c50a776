#pragma once
// Catch2 prints the run's kinds by their names in a failed assertion.

#include <catch2/catch.hpp>
#include <string>

#include "core/kinds.hpp"

namespace Catch {
template <>
struct StringMaker<chute::Guard> {
  static std::string convert(chute::Guard g) { return std::string(chute::name_of(g)); }
};
template <>
struct StringMaker<chute::RunStatus> {
  static std::string convert(chute::RunStatus s) { return std::string(chute::name_of(s)); }
};
}  // namespace Catch
