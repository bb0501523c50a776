#pragma once
// What `chute-sim check` prints before a long run: the numbers that tell whether a scene is
// physical (overlaps small against R), resolvable (collision time against dt) and affordable.

#include <string>
#include <vector>

#include "core/scene.hpp"
#include "setup/radii.hpp"

namespace chute {

struct DerivedQuantities {
  long flow_discs = 0, bed_discs = 0;
  double radius_min = 0, radius_max = 0, mass_min = 0, mass_max = 0;  // over the flowing discs
  double chute_length = 0;        // fitted L, m
  double column_rows = 0;         // N / (discs per close-packed row)
  double weight_overlap_ratio = 0;// bottom-contact overlap under the flow's weight, / R
  double first_impact_speed = 0;  // lowest lattice row landing on the bed, m/s
  double hertz_time_first_impact = 0, hertz_time_1 = 0, hertz_time_10 = 0;  // s
  double gamma_N_dt = 0;
  double resting_damping_ratio = 0;  // gamma_N / (2 omega_0) of a disc resting under its weight
  double simulated_time = 0;
  double memory_bytes = 0;
  double output_bytes = 0;  // upper bound of the output file (setup/budget.hpp)
  long energy_frames = 0, trajectory_frames = 0;
  bool radii_drawn = false;   // particles.radius is a distribution: the sample a run would draw
  RadiusSample radius_sample;
};

// Counts the bed and a lattice start arithmetically (no memory per disc) and reads a start file;
// checks them as make_engine does, so it throws what a run would throw before any work.
DerivedQuantities derive_quantities(const Scene& scene);

// Elastic collision time of the Hertz law at impact speed v (docs/model.md, Landau-Lifshitz):
// t_c = 3.218 (M_eff / k_N)^{2/5} v^{-1/5}.
double hertz_collision_time(double m_eff, double k_N, double speed);

// `tolerance`: the relative restitution error above which `check` warns (docs/reports/accuracy.md).
std::string format_derived(const DerivedQuantities& q, const Scene& scene, double tolerance = 0.01);

}  // namespace chute
