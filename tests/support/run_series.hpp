#pragma once
// The physics time series of a run file, and the check that two runs wrote them bit for bit
// (a resumed run against an uninterrupted one).

#include <catch2/catch.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "io/run_reader.hpp"
#include "support/child_process.hpp"
#include "support/shell_support.hpp"

namespace chute::testing {

inline const std::vector<std::string> kPhysicsSeries = {
    "/particles/flow/position/step",          "/particles/flow/position/time",
    "/particles/flow/position/value",         "/particles/flow/image/value",
    "/particles/flow/velocity/value",         "/particles/flow/angular_velocity/value",
    "/observables/energy/kinetic_translational/step", "/observables/energy/kinetic_translational/value",
    "/observables/energy/kinetic_rotational/value",   "/observables/energy/elastic/value",
    "/observables/energy/potential_gravity/value",    "/observables/energy/dissipated_normal/value",
    "/observables/energy/dissipated_tangential/value", "/observables/energy/total/value"};

// scripts/tools/h5same on `paths` of two files (the whole files when none): exit 0 when they are
// the same objects, shapes, types, attributes and bits; its output names the first differences.
inline ShellResult h5same(const std::filesystem::path& a, const std::filesystem::path& b,
                          const std::vector<std::string>& paths = {}) {
  std::string command = std::string(CHUTE_PYTHON) + " " +
                        quoted(std::filesystem::path(CHUTE_SOURCE_DIR) / "scripts/tools/h5same.py") + " " + quoted(a) +
                        " " + quoted(b);
  for (const std::string& path : paths) command += " " + quoted(std::filesystem::path(path));
  return shell(command);
}

// Every series of kPhysicsSeries in both files: the same shapes, types, attributes and bits
// (h5same), and none of them empty.
inline void require_identical_series(const std::filesystem::path& a, const std::filesystem::path& b) {
  for (const std::string& name : kPhysicsSeries) {
    INFO(name << " in " << a);
    REQUIRE(!read_dataset_doubles(a.string(), name).empty());
  }
  const ShellResult same = h5same(a, b, kPhysicsSeries);
  INFO(same.output);
  CHECK(same.code == 0);
}

}  // namespace chute::testing
