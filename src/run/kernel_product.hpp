#pragma once
// The kernel template and the product of one normal law with every tangential part and
// integrator (included by run/kernels_*.cpp only: each instantiates one law's kernels).

#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "core/contact_laws.hpp"
#include "core/kinds.hpp"
#include "kernel/chute_forces.hpp"
#include "kernel/integrators.hpp"
#include "kernel/split_damping.hpp"
#include "run/kernels.hpp"

namespace chute {

template <class Law, class Integrator>
class Kernel final : public KernelBase {
 public:
  Kernel(ForcesFor<Law, Integrator> forces, Integrator integrator)
      : forces_(std::move(forces)), integrator_(std::move(integrator)) {}

  std::string name() const override {
    std::string integrator_name = Integrator::name();
    if constexpr (requires { integrator_.first_coefficient(); })
      integrator_name += integrator_.first_coefficient() == 3.0 / 20.0 ? "(3/20)" : "(3/16)";
    // The pair loop's variant too (ChuteForces::note_materials), decided at the first force
    // evaluation from the discs, which keep their radii and masses all run. The split method's
    // pairwise relaxation has one loop for all discs.
    const std::string law = forces_.law().name();
    if constexpr (requires { Integrator::relaxes_contacts; }) return integrator_name + " x " + law;
    return integrator_name + " x " + law + (forces_.uniform_discs() ? " x uniform-discs" : " x mixed-discs");
  }

  // The start evaluates the forces at the initial state without stepping to it: the springs
  // and the rolling cap hold still.
  void start(Discs& d, DissipationLedger& ledger, double dt) override {
    forces_.set_stepping(0.0);
    integrator_.start(d, forces_, dt);
    forces_.set_stepping(dt);
    ledger.last_power_normal = forces_.tally().power_normal;
    ledger.last_power_tangential = forces_.tally().power_tangential;
  }

  // The hot loop. Dissipated energy integrates the loss rate of each force evaluation with
  // the trapezoidal rule. Returns the steps done: fewer than asked when a guard trips.
  long advance(Discs& d, DissipationLedger& ledger, double dt, long steps, long first_step,
               const GuardLimits& limits, GuardTrip& trip) override {
    const double length = forces_.setup().length;
    const double speed_limit_sq = limits.max_step_fraction * limits.max_step_fraction / (dt * dt);
    long s = 0;  // steps done before this one
    // After each force evaluation: the ledger, then the guards (true: one tripped, stop).
    auto after_step = [&]() -> bool {
      const ForceTally& t = forces_.tally();
      ledger.normal += 0.5 * dt * (ledger.last_power_normal + t.power_normal);
      ledger.tangential += 0.5 * dt * (ledger.last_power_tangential + t.power_tangential);
      ledger.last_power_normal = t.power_normal;
      ledger.last_power_tangential = t.power_tangential;
      if constexpr (requires { Integrator::relaxes_contacts; }) {
        const RelaxationLosses lost = forces_.take_losses();
        ledger.normal += lost.normal;
        ledger.tangential += lost.tangential;
      }
      // Guards on the state the force evaluation saw (for Gear, the predicted one), which the
      // integrator has not changed yet.
      const std::size_t n = d.size();
      auto disc = [n](std::size_t i) { return i < n ? std::vector<std::int64_t>{static_cast<std::int64_t>(i)}
                                                    : std::vector<std::int64_t>{}; };
      if (!t.finite) {
        trip = {first_step + s + 1, Guard::non_finite_state, {}, NAN, 0};
      } else if (t.max_overlap_ratio > limits.max_overlap) {
        auto ids = disc(t.overlap_i);
        for (auto j : disc(t.overlap_j)) ids.push_back(j);
        trip = {first_step + s + 1, Guard::overlap, ids, t.max_overlap_ratio, limits.max_overlap};
      } else if (t.max_speed_per_radius_sq > speed_limit_sq) {
        if constexpr (!requires { Integrator::relaxes_contacts; }) forces_.locate_extremes(d);
        trip = {first_step + s + 1, Guard::step_length, disc(t.fastest), std::sqrt(t.max_speed_per_radius_sq) * dt,
                limits.max_step_fraction};
      } else if (limits.bed_below && t.lowest_height < 0) {
        if constexpr (!requires { Integrator::relaxes_contacts; }) forces_.locate_extremes(d);
        trip = {first_step + s + 1, Guard::below_bed, disc(t.lowest), t.lowest_height, 0};
      }
      ++s;
      return trip.tripped();
    };
    return integrator_.run(d, forces_, dt, length, steps, after_step);
  }

  std::vector<NamedArray> integrator_state() const override { return integrator_.state_views(); }
  void set_integrator_state(std::vector<NamedArray> state) override { integrator_.set_state(std::move(state)); }
  const std::vector<double>& neighbour_origin_x() const override { return forces_.neighbour_origin_x(); }
  const std::vector<double>& neighbour_origin_y() const override { return forces_.neighbour_origin_y(); }
  void restore_neighbours(const Discs& d, const std::vector<double>& x0, const std::vector<double>& y0) override {
    forces_.restore_neighbours(d, x0, y0);
  }
  std::vector<double> contact_history(std::size_t n) const override { return forces_.contact_history(n); }
  void set_contact_history(const std::vector<double>& triples, std::size_t n) override {
    forces_.set_contact_history(triples, n);
  }
  bool has_history() const override { return Law::has_history; }
  void set_threads(int threads, std::size_t threaded_from) override { forces_.set_threads(threads, threaded_from); }
  double max_overlap_ratio() const override { return forces_.tally().max_overlap_ratio; }
  long neighbour_builds() const override { return forces_.neighbour_builds(); }
  std::size_t occupied_cells() const override { return forces_.occupied_cells(); }
  double elastic_energy(const Discs& d) override { return forces_.elastic_energy(d); }
  void contacts(const Discs& d, ContactList& out) override { forces_.collect_contacts(d, out); }

 private:
  ForcesFor<Law, Integrator> forces_;
  Integrator integrator_;
};

// One law with the scene's integrator.
template <class Law>
std::unique_ptr<KernelBase> kernel_for_law(const Law& law, const Scene& s, BedDiscs bed, const ForceSetup& setup) {
  auto with = [&]<class Integrator>(Integrator integrator) -> std::unique_ptr<KernelBase> {
    return std::make_unique<Kernel<Law, Integrator>>(ForcesFor<Law, Integrator>(law, std::move(bed), setup),
                                                     std::move(integrator));
  };
  constexpr bool kSplits = !Law::has_history && !Law::has_rolling;  // the split method relaxes neither
  switch (s.integration.integrator) {
    case IntegratorKind::gear_3_16:
      return with(GearPredictorCorrector<Law::uses_rotation>(3.0 / 16.0));
    case IntegratorKind::gear_3_20:
      return with(GearPredictorCorrector<Law::uses_rotation>(3.0 / 20.0));
    case IntegratorKind::verlet_exact_damping:
      if constexpr (kSplits) return with(VerletExactDamping<Law::uses_rotation>{});
      throw std::logic_error("the scene loader lets verlet-exact-damping through with " + law.name());
    case IntegratorKind::velocity_verlet:
      break;
  }
  return with(VelocityVerlet<Law::uses_rotation>{});
}

// The tangential part (and rolling resistance) a scene's effects ask for, with a normal law:
// none, haff_werner, cundall_strack, each of the last two with or without rolling resistance.
template <class Normal>
std::unique_ptr<KernelBase> make_kernel_for(const Normal& normal, const Scene& s, BedDiscs bed, const ForceSetup& setup) {
  const Scene::Contact& c = s.contact;
  const bool rolling = s.effects.rolling != RollingLaw::none;
  const RollingResistance resistance{s.effects.rolling == RollingLaw::constant_torque ? c.mu_R : 0.0,
                                     s.effects.rolling == RollingLaw::viscous ? c.eta_R : 0.0,
                                     1.0 / s.integration.dt};
  const TangentialReading reading = tangential_reading_of(s);
  switch (s.effects.friction) {
    case FrictionLaw::none:
      return kernel_for_law(ContactLaw<Normal, NoFriction>{normal, {}}, s, std::move(bed), setup);
    case FrictionLaw::haff_werner: {
      const HaffWernerFriction f{c.gamma_S, c.mu};
      if (rolling)
        return kernel_for_law(ContactLaw<Normal, HaffWernerFriction, RollingResistance>{normal, f, resistance, reading}, s,
                              std::move(bed), setup);
      return kernel_for_law(ContactLaw<Normal, HaffWernerFriction>{normal, f, {}, reading}, s, std::move(bed), setup);
    }
    case FrictionLaw::cundall_strack: {
      const CundallStrackFriction f{c.k_T, c.gamma_T, c.mu, s.integration.dt, 1.0 / s.integration.dt};
      if (rolling)
        return kernel_for_law(ContactLaw<Normal, CundallStrackFriction, RollingResistance>{normal, f, resistance, reading}, s,
                              std::move(bed), setup);
      return kernel_for_law(ContactLaw<Normal, CundallStrackFriction>{normal, f, {}, reading}, s, std::move(bed), setup);
    }
  }
  throw std::logic_error("unknown effects.friction");
}

}  // namespace chute
