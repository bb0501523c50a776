#pragma once
// The physics time series of a run file, and the check that two runs wrote them bit for bit
// (a resumed run against an uninterrupted one).

#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "io/run_reader.hpp"

namespace chute::testing {

inline const std::vector<std::string> kPhysicsSeries = {
    "/particles/flow/position/step",          "/particles/flow/position/time",
    "/particles/flow/position/value",         "/particles/flow/image/value",
    "/particles/flow/velocity/value",         "/particles/flow/angular_velocity/value",
    "/observables/energy/kinetic_translational/step", "/observables/energy/kinetic_translational/value",
    "/observables/energy/kinetic_rotational/value",   "/observables/energy/elastic/value",
    "/observables/energy/potential_gravity/value",    "/observables/energy/dissipated_normal/value",
    "/observables/energy/dissipated_tangential/value", "/observables/energy/total/value"};

// Every series of kPhysicsSeries in both files, memcmp of the doubles as stored; the message
// names the first element that differs.
inline void require_identical_series(const std::filesystem::path& a, const std::filesystem::path& b) {
  for (const std::string& name : kPhysicsSeries) {
    const std::vector<double> x = read_dataset_doubles(a.string(), name);
    const std::vector<double> y = read_dataset_doubles(b.string(), name);
    INFO(name << ": " << x.size() << " and " << y.size() << " values");
    REQUIRE(x.size() == y.size());
    REQUIRE(!x.empty());
    std::size_t first_difference = x.size();
    for (std::size_t k = 0; k < x.size() && first_difference == x.size(); ++k)
      if (std::memcmp(&x[k], &y[k], sizeof(double)) != 0) first_difference = k;
    INFO("first difference at element " << first_difference);
    CHECK(first_difference == x.size());
  }
}

}  // namespace chute::testing
