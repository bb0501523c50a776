#include "run/engine.hpp"

#include <algorithm>
#include <limits>
#include <cmath>
#include <variant>

#include <optional>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "core/contact_laws.hpp"
#include "core/errors.hpp"
#include "core/kinds.hpp"
#include "kernel/chute_forces.hpp"
#include "kernel/integrators.hpp"
#include "kernel/split_damping.hpp"
#include "setup/initial_state.hpp"

namespace chute {

namespace {

template <class Law, class Integrator>
struct Kernel {
  ForcesFor<Law, Integrator> forces;
  Integrator integrator;

  std::string name() const {
    std::string integrator_name = Integrator::name();
    if constexpr (requires { integrator.first_coefficient(); })
      integrator_name += integrator.first_coefficient() == 3.0 / 20.0 ? "(3/20)" : "(3/16)";
    // The pair loop's variant too (ChuteForces::note_materials), decided at the first force
    // evaluation from the discs, which keep their radii and masses all run. The split method's
    // pairwise relaxation has one loop for all discs.
    if constexpr (requires { Integrator::relaxes_contacts; }) return integrator_name + " x " + Law::name();
    return integrator_name + " x " + Law::name() + (forces.uniform_discs() ? " x uniform-discs" : " x mixed-discs");
  }

  void start(Discs& d, DissipationLedger& ledger, double dt) {
    integrator.start(d, forces, dt);
    ledger.last_power_normal = forces.tally().power_normal;
    ledger.last_power_tangential = forces.tally().power_tangential;
  }

  // The hot loop. Dissipated energy integrates the loss rate of each force evaluation with
  // the trapezoidal rule. Returns the steps done: fewer than asked when a guard trips.
  long advance(Discs& d, DissipationLedger& ledger, double dt, long steps, long first_step,
               const GuardLimits& limits, GuardTrip& trip) {
    const double length = forces.setup().length;
    const double speed_limit_sq = limits.max_step_fraction * limits.max_step_fraction / (dt * dt);
    long s = 0;  // steps done before this one
    // After each force evaluation: the ledger, then the guards (true: one tripped, stop).
    auto after_step = [&]() -> bool {
      const ForceTally& t = forces.tally();
      ledger.normal += 0.5 * dt * (ledger.last_power_normal + t.power_normal);
      ledger.tangential += 0.5 * dt * (ledger.last_power_tangential + t.power_tangential);
      ledger.last_power_normal = t.power_normal;
      ledger.last_power_tangential = t.power_tangential;
      if constexpr (requires { Integrator::relaxes_contacts; }) {
        const RelaxationLosses lost = forces.take_losses();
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
        if constexpr (!requires { Integrator::relaxes_contacts; }) forces.locate_extremes(d);
        trip = {first_step + s + 1, Guard::step_length, disc(t.fastest), std::sqrt(t.max_speed_per_radius_sq) * dt,
                limits.max_step_fraction};
      } else if (limits.bed_below && t.lowest_height < 0) {
        if constexpr (!requires { Integrator::relaxes_contacts; }) forces.locate_extremes(d);
        trip = {first_step + s + 1, Guard::below_bed, disc(t.lowest), t.lowest_height, 0};
      }
      ++s;
      return trip.tripped();
    };
    return integrator.run(d, forces, dt, length, steps, after_step);
  }
};

// ----- the compile-time axes: law (normal form x friction) x integrator -----------------------
// Every form of every registered normal law (core/contact_laws.hpp): elastic, damped, damped and
// clamped.
template <class Family>
using FormsOf = std::tuple<typename Family::Elastic, typename Family::template Damped<false>,
                           typename Family::template Damped<true>>;
template <class List>
struct NormalFormsOf;
template <class... Families>
struct NormalFormsOf<NormalLawList<Families...>> {
  using type = decltype(std::tuple_cat(std::declval<FormsOf<Families>>()...));
};
using NormalForms = NormalFormsOf<RegisteredNormalLaws>::type;
using FrictionForms = std::tuple<NoFriction, HaffWernerFriction>;

// Every (normal form, friction) pair as a law.
template <class Normal, class Frictions>
struct LawsWith;
template <class Normal, class... Friction>
struct LawsWith<Normal, std::tuple<Friction...>> {
  using type = std::tuple<ContactLaw<Normal, Friction>...>;
};
template <class Normals, class Frictions>
struct LawsOf;
template <class... Normal, class Frictions>
struct LawsOf<std::tuple<Normal...>, Frictions> {
  using type = decltype(std::tuple_cat(std::declval<typename LawsWith<Normal, Frictions>::type>()...));
};
using Laws = LawsOf<NormalForms, FrictionForms>::type;

// Every law with each of the three integrator families: the only place where the product is
// spelled out (for the paper's law: 3 normal forms x 2 frictions x 3 integrators, 18 kernels).
template <class LawTuple>
struct KernelVariant;
template <class... L>
struct KernelVariant<std::tuple<L...>> {
  using type = std::variant<Kernel<L, GearPredictorCorrector<L::uses_rotation>>...,
                            Kernel<L, VelocityVerlet<L::uses_rotation>>...,
                            Kernel<L, VerletExactDamping<L::uses_rotation>>...>;
};
using AnyKernel = KernelVariant<Laws>::type;

template <class Law>
AnyKernel kernel_for_law(const Law& law, const Scene& s, BedDiscs bed, const ForceSetup& setup) {
  auto with = [&]<class Integrator>(Integrator integrator) -> AnyKernel {
    return Kernel<Law, Integrator>{ForcesFor<Law, Integrator>(law, std::move(bed), setup), std::move(integrator)};
  };
  switch (s.integration.integrator) {
    case IntegratorKind::gear_3_16:
      return with(GearPredictorCorrector<Law::uses_rotation>(3.0 / 16.0));
    case IntegratorKind::gear_3_20:
      return with(GearPredictorCorrector<Law::uses_rotation>(3.0 / 20.0));
    case IntegratorKind::verlet_exact_damping:
      return with(VerletExactDamping<Law::uses_rotation>{});
    case IntegratorKind::velocity_verlet:
      break;
  }
  return with(VelocityVerlet<Law::uses_rotation>{});
}

template <class Forms>
struct VariantOf;
template <class... Form>
struct VariantOf<std::tuple<Form...>> {
  using type = std::variant<Form...>;
};
using AnyNormal = VariantOf<NormalForms>::type;
using AnyFriction = VariantOf<FrictionForms>::type;

// The form of a normal law a scene's effects ask for.
template <class Family>
AnyNormal normal_form(const Scene& s) {
  if (!s.effects.normal_damping) return Family::elastic(s.contact);
  if (s.effects.clamp_normal_force) return Family::template damped<true>(s.contact);
  return Family::template damped<false>(s.contact);
}
template <class... Families>
AnyNormal chosen_normal(const Scene& s, NormalLawList<Families...>) {
  std::optional<AnyNormal> chosen;
  ((s.contact.normal_law == Families::scene_name ? (chosen = normal_form<Families>(s), true) : false) || ...);
  if (!chosen) throw std::logic_error("contact.normal_law '" + s.contact.normal_law + "' is not registered");
  return *chosen;
}

// The one place where scene switches become types.
AnyKernel make_kernel(const Scene& s, BedDiscs bed, const ForceSetup& setup) {
  const AnyNormal normal = chosen_normal(s, RegisteredNormalLaws{});
  const AnyFriction friction = s.effects.friction == FrictionLaw::haff_werner
                                   ? AnyFriction{HaffWernerFriction{s.contact.gamma_S, s.contact.mu}}
                                   : AnyFriction{NoFriction{}};
  return std::visit(
      [&](const auto& n, const auto& f) {
        using Law = ContactLaw<std::decay_t<decltype(n)>, std::decay_t<decltype(f)>>;
        return kernel_for_law(Law{n, f}, s, std::move(bed), setup);
      },
      normal, friction);
}

std::string describe_effects(const Scene& s) {
  const bool friction = s.effects.friction == FrictionLaw::haff_werner;
  std::string e = "normal=" + s.contact.normal_law + (s.effects.normal_damping ? "+linear-damping" : "");
  e += s.effects.clamp_normal_force ? ", clamp=on" : ", clamp=off";
  e += friction ? ", friction=haff-werner, rotation=on" : ", friction=none, rotation=off";
  e += s.effects.gravity ? ", gravity=on" : ", gravity=off";
  e += ", bed=" + to_string(s.bed.type);
  if (s.bed.type != BedType::none)
    e += ", bed_effective_mass=" + to_string(s.bed.effective_mass);
  return e;
}

}  // namespace

struct Engine::KernelHolder {
  AnyKernel kernel;
};

Engine::Engine(const Scene& s, Chute chute, Discs discs)
    : chute_(std::move(chute)), discs_(std::move(discs)), dt_(s.integration.dt) {
  const double alpha = s.chute.angle_deg * M_PI / 180.0;
  // Eqs. 1-2 with the flow towards -x (docs/model.md): g = -|g| (sin alpha, cos alpha).
  const double g = s.effects.gravity ? s.chute.gravity : 0.0;
  gravity_x_ = -g * std::sin(alpha);
  gravity_y_ = -g * std::cos(alpha);
  double max_radius = 0;
  for (double r : discs_.radius) max_radius = std::max(max_radius, r);
  for (double r : chute_.bed.radius) max_radius = std::max(max_radius, r);
  ForceSetup setup;
  setup.gravity_x = gravity_x_;
  setup.gravity_y = gravity_y_;
  setup.length = chute_.length;
  setup.cell_size = 2.0 * max_radius;
  setup.bed_mass = s.particles.mass;
  setup.bed_infinite_mass = s.bed.effective_mass == BedEffectiveMass::infinite_mass;
  setup.flat_wall = s.bed.type == BedType::flat;
  if (chute_.length < 2.0 * setup.cell_size)
    throw SceneError("chute.length_R", 0,
                     "chute.length_R: the chute (L = " + std::to_string(chute_.length) +
                         " m) must be at least 4 times the largest disc radius (" +
                         std::to_string(max_radius) + " m) for the periodic neighbour search");
  limits_.max_overlap = s.guards.max_overlap;
  limits_.max_step_fraction = s.guards.max_step_fraction;
  limits_.bed_below = s.bed.type != BedType::none;
  kernel_ = std::make_unique<KernelHolder>(KernelHolder{make_kernel(s, chute_.bed, setup)});
  effect_set_ = describe_effects(s);
  std::visit([&](auto& k) { k.start(discs_, ledger_, dt_); }, kernel_->kernel);
}

EngineState Engine::state_views() const {
  EngineState s;
  s.step = step_;
  s.integrator = std::visit([](const auto& k) { return k.integrator.state_views(); }, kernel_->kernel);
  s.ledger = ledger_;
  s.limits = limits_;
  return s;  // no discs and no neighbour origin: read them from discs() and neighbour_origin_*()
}

const std::vector<double>& Engine::neighbour_origin_x() const {
  return std::visit([](const auto& k) -> const std::vector<double>& { return k.forces.neighbour_origin_x(); },
                    kernel_->kernel);
}
const std::vector<double>& Engine::neighbour_origin_y() const {
  return std::visit([](const auto& k) -> const std::vector<double>& { return k.forces.neighbour_origin_y(); },
                    kernel_->kernel);
}

void Engine::restore(EngineState&& s) {
  const std::size_t n = discs_.size();
  Discs& d = s.discs;
  for (const auto* v : {&d.x, &d.y, &d.vx, &d.vy, &d.omega, &d.fx, &d.fy, &d.torque})
    if (v->size() != n) throw std::invalid_argument("Engine::restore: the state holds another number of discs");
  if (d.image.size() != n) throw std::invalid_argument("Engine::restore: the state holds another number of discs");
  // Material (radius, mass, inertia) stays as built; only what changes in time is restored.
  discs_.x = std::move(d.x), discs_.y = std::move(d.y), discs_.image = std::move(d.image);
  discs_.vx = std::move(d.vx), discs_.vy = std::move(d.vy), discs_.omega = std::move(d.omega);
  discs_.fx = std::move(d.fx), discs_.fy = std::move(d.fy), discs_.torque = std::move(d.torque);
  std::visit([&](auto& k) { k.integrator.set_state(std::move(s.integrator)); }, kernel_->kernel);
  if (s.neighbour_x0.size() == n && s.neighbour_y0.size() == n)
    std::visit([&](auto& k) { k.forces.restore_neighbours(discs_, s.neighbour_x0, s.neighbour_y0); }, kernel_->kernel);
  ledger_ = s.ledger;
  limits_ = s.limits;
  step_ = s.step;
  trip_ = {};
}

Engine::~Engine() = default;
Engine::Engine(Engine&&) noexcept = default;

void Engine::advance(long steps) {
  step_ += std::visit([&](auto& k) { return k.advance(discs_, ledger_, dt_, steps, step_, limits_, trip_); },
                      kernel_->kernel);
}

void Engine::set_threads(int threads) {
  threads_ = std::max(1, threads);
  std::visit([&](auto& k) { k.forces.set_threads(threads_); }, kernel_->kernel);
}

std::string Engine::kernel_name() const {
  return std::visit([](const auto& k) { return k.name(); }, kernel_->kernel);
}

std::string Engine::effect_set() const { return effect_set_; }

double Engine::max_overlap_ratio() const {
  return std::visit([](const auto& k) { return k.forces.tally().max_overlap_ratio; }, kernel_->kernel);
}

long Engine::neighbour_builds() const {
  return std::visit([](const auto& k) { return k.forces.neighbour_builds(); }, kernel_->kernel);
}

std::size_t Engine::occupied_cells() const {
  return std::visit([](const auto& k) { return k.forces.occupied_cells(); }, kernel_->kernel);
}

bool Engine::state_is_finite() const {
  double sum = 0;
  for (std::size_t i = 0; i < discs_.size(); ++i)
    sum += discs_.x[i] + discs_.y[i] + discs_.vx[i] + discs_.vy[i] + discs_.omega[i];
  return std::isfinite(sum);
}

EnergySample Engine::energy() {
  EnergySample e;
  e.step = step_;
  e.time = time();
  const Discs& d = discs_;
  for (std::size_t i = 0; i < d.size(); ++i) {
    e.kinetic_translational += 0.5 * d.mass[i] * (d.vx[i] * d.vx[i] + d.vy[i] * d.vy[i]);
    e.kinetic_rotational += 0.5 * d.inertia[i] * d.omega[i] * d.omega[i];
    const double unwrapped_x = d.x[i] + static_cast<double>(d.image[i]) * chute_.length;
    e.potential_gravity -= d.mass[i] * (gravity_x_ * unwrapped_x + gravity_y_ * d.y[i]);
  }
  e.elastic = std::visit([&](auto& k) { return k.forces.elastic_energy(d); }, kernel_->kernel);
  e.dissipated_normal = ledger_.normal;
  e.dissipated_tangential = ledger_.tangential;
  return e;
}

Engine make_engine(const Scene& scene) {
  Chute chute = build_chute(scene);
  Discs discs = initial_discs(scene, chute.length);
  return Engine(scene, std::move(chute), std::move(discs));
}

}  // namespace chute
