#include "run/engine.hpp"

#include <algorithm>
#include <limits>
#include <cmath>

#include <stdexcept>
#include <utility>

#include "core/contact_laws.hpp"
#include "core/errors.hpp"
#include "core/kinds.hpp"
#include "run/kernels.hpp"
#include "setup/initial_state.hpp"

namespace chute {

namespace {

// The one place where scene switches become types: the normal law named by the scene, then
// (make_kernel_for) its tangential part, rolling resistance and integrator.
template <class... Laws>
std::unique_ptr<KernelBase> make_kernel(const Scene& s, BedDiscs bed, const ForceSetup& setup, NormalLawList<Laws...>) {
  std::unique_ptr<KernelBase> made;
  ((s.contact.normal_law == Laws::scene_name ? (made = make_kernel_for(normal_law_of(s, Laws{}), s, std::move(bed), setup), true)
                                             : false) ||
   ...);
  if (!made) throw std::logic_error("contact.normal_law '" + s.contact.normal_law + "' is not registered");
  return made;
}

std::string describe_effects(const Scene& s) {
  const bool friction = s.effects.friction != FrictionLaw::none;
  std::string e = "normal=" + s.contact.normal_law + (s.effects.normal_damping ? "+linear-damping" : "");
  e += s.effects.clamp_normal_force ? ", clamp=on" : ", clamp=off";
  if (friction)
    e += s.effects.friction == FrictionLaw::cundall_strack ? ", friction=cundall-strack, rotation=on"
                                                           : ", friction=haff-werner, rotation=on";
  else
    e += ", friction=none, rotation=off";
  if (s.effects.rolling != RollingLaw::none) e += ", rolling_resistance=" + to_string(s.effects.rolling);
  // The readings of the paper's open choices, named only where they differ from the default.
  if (s.effects.damping_phase != DampingPhase::always) e += ", normal_damping_while=" + to_string(s.effects.damping_phase);
  if (s.effects.slip != SlipReading::physical) e += ", slip_velocity=" + to_string(s.effects.slip);
  if (s.effects.coulomb_cap != CoulombCap::total_normal_force) e += ", coulomb_cap=" + to_string(s.effects.coulomb_cap);
  if (s.effects.lever_arm != LeverArm::contact_point) e += ", lever_arm=" + to_string(s.effects.lever_arm);
  if (!s.bed.friction) e += ", bed_friction=off";
  if (s.integration.contact_onset != ContactOnset::sampled) e += ", contact_onset=" + to_string(s.integration.contact_onset);
  e += s.effects.gravity ? ", gravity=on" : ", gravity=off";
  e += ", bed=" + to_string(s.bed.type);
  if (s.bed.type != BedType::none)
    e += ", bed_effective_mass=" + to_string(s.bed.effective_mass);
  return e;
}

}  // namespace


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
  setup.bed_mass = bed_disc_mass_of(s);
  setup.bed_infinite_mass = s.bed.effective_mass == BedEffectiveMass::infinite_mass;
  setup.flat_wall = s.bed.type == BedType::flat;
  setup.bed_friction = s.bed.friction;
  setup.lever_overlap_share = s.effects.lever_arm == LeverArm::radius ? 0.0 : 0.5;
  const bool resolved = s.integration.contact_onset == ContactOnset::resolved;
  setup.onset_half_window = resolved ? 0.5 * s.integration.dt : 0.0;
  setup.predicted_velocities = resolved && s.integration.integrator == IntegratorKind::velocity_verlet;
  if (chute_.length < 2.0 * setup.cell_size)
    throw SceneError("chute.length_R", 0,
                     "chute.length_R: the chute (L = " + std::to_string(chute_.length) +
                         " m) must be at least 4 times the largest disc radius (" +
                         std::to_string(max_radius) + " m) for the periodic neighbour search");
  limits_.max_overlap = s.guards.max_overlap;
  limits_.max_step_fraction = s.guards.max_step_fraction;
  limits_.bed_below = s.bed.type != BedType::none;
  kernel_ = make_kernel(s, chute_.bed, setup, RegisteredNormalLaws{});
  effect_set_ = describe_effects(s);
  kernel_->start(discs_, ledger_, dt_);
}

EngineState Engine::state_views() const {
  EngineState s;
  s.step = step_;
  s.integrator = kernel_->integrator_state();
  s.contact_history = kernel_->contact_history(discs_.size());
  s.ledger = ledger_;
  s.limits = limits_;
  return s;  // no discs and no neighbour origin: read them from discs() and neighbour_origin_*()
}

bool Engine::has_contact_history() const { return kernel_->has_history(); }

const std::vector<double>& Engine::neighbour_origin_x() const {
  return kernel_->neighbour_origin_x();
}
const std::vector<double>& Engine::neighbour_origin_y() const {
  return kernel_->neighbour_origin_y();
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
  kernel_->set_integrator_state(std::move(s.integrator));
  if (s.neighbour_x0.size() == n && s.neighbour_y0.size() == n)
    kernel_->restore_neighbours(discs_, s.neighbour_x0, s.neighbour_y0);
  if (kernel_->has_history()) kernel_->set_contact_history(s.contact_history, n);
  ledger_ = s.ledger;
  limits_ = s.limits;
  step_ = s.step;
  trip_ = {};
}

Engine::~Engine() = default;
Engine::Engine(Engine&&) noexcept = default;

void Engine::advance(long steps) {
  step_ += kernel_->advance(discs_, ledger_, dt_, steps, step_, limits_, trip_);
}

void Engine::set_threads(int threads, std::size_t threaded_from) {
  threads_ = std::max(1, threads);
  kernel_->set_threads(threads_, threaded_from);
}

std::string Engine::kernel_name() const {
  return kernel_->name();
}

std::string Engine::effect_set() const { return effect_set_; }

double Engine::max_overlap_ratio() const {
  return kernel_->max_overlap_ratio();
}

long Engine::neighbour_builds() const {
  return kernel_->neighbour_builds();
}

std::size_t Engine::occupied_cells() const {
  return kernel_->occupied_cells();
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
  e.elastic = kernel_->elastic_energy(d);
  e.dissipated_normal = ledger_.normal;
  e.dissipated_tangential = ledger_.tangential;
  return e;
}

void Engine::contacts(ContactList& out) { kernel_->contacts(discs_, out); }

void Engine::contacts_of(const Discs& state, ContactList& out) {
  if (kernel_->has_history())
    throw std::logic_error("Engine::contacts_of: the law's tangential springs are not part of a stored state");
  if (state.size() != discs_.size()) throw std::invalid_argument("Engine::contacts_of: another number of discs");
  kernel_->contacts(state, out);
}

Engine make_engine(const Scene& scene) {
  Chute chute = build_chute(scene);
  Discs discs = initial_discs(scene, chute.length);
  return Engine(scene, std::move(chute), std::move(discs));
}

}  // namespace chute
