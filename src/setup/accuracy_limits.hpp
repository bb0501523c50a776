#pragma once
// What docs/reports/accuracy.md measured, in the form `chute-sim check` needs to warn before a run:
// the largest stable dt of each integrator and the restitution error it makes per collision
// resolution. The numbers come from scripts/experiments/work-precision.sh (out/work-precision/stability.csv
// and results.csv); rerun it and update accuracy_limits.cpp when the methods change.

#include <string>
#include <vector>

#include "core/scene.hpp"

namespace chute {

// Warnings for a scene's integration settings: beyond the measured stability limit of its
// integrator, or an expected restitution error above `tolerance` (relative, e.g. 0.01).
std::vector<std::string> integration_warnings(const Scene& scene, double first_impact_hertz_time,
                                              double fast_hertz_time, double tolerance);

// Expected worst relative restitution error of a binary collision resolved by
// `steps_per_collision` steps (log-log interpolation of the measured table; clamped at its ends).
double expected_restitution_error(IntegratorKind integrator, double steps_per_collision);

}  // namespace chute
