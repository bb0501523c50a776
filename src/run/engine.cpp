#include "run/engine.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <ctime>
#include <variant>

#include "kernel/chute_forces.hpp"
#include "core/errors.hpp"
#include "setup/initial_state.hpp"
#include "kernel/integrators.hpp"
#include "observe/observers.hpp"
#include "scene/scene_loader.hpp"
#include "version.hpp"

namespace chute {

namespace {

template <class Law, class Integrator>
struct Kernel {
  ChuteForces<Law> forces;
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
        trip = {first_step + s + 1, "non-finite state", {}, NAN, 0};
      } else if (t.max_overlap_ratio > limits.max_overlap) {
        auto ids = disc(t.overlap_i);
        for (auto j : disc(t.overlap_j)) ids.push_back(j);
        trip = {first_step + s + 1, "overlap", ids, t.max_overlap_ratio, limits.max_overlap};
      } else if (t.max_speed_per_radius_sq > speed_limit_sq) {
        if constexpr (!requires { Integrator::relaxes_contacts; }) forces.locate_extremes(d);
        trip = {first_step + s + 1, "step length", disc(t.fastest), std::sqrt(t.max_speed_per_radius_sq) * dt,
                limits.max_step_fraction};
      } else if (limits.bed_below && t.lowest_height < 0) {
        if constexpr (!requires { Integrator::relaxes_contacts; }) forces.locate_extremes(d);
        trip = {first_step + s + 1, "below the bed", disc(t.lowest), t.lowest_height, 0};
      }
      ++s;
      return trip.tripped();
    };
    return integrator.run(d, forces, dt, length, steps, after_step);
  }
};

template <class... Laws>
struct KernelVariant {
  using type = std::variant<Kernel<Laws, GearPredictorCorrector<Laws::uses_rotation>>...,
                            Kernel<Laws, VelocityVerlet<Laws::uses_rotation>>...,
                            Kernel<Laws, VerletExactDamping<Laws::uses_rotation>>...>;
};

// Six laws (normal: elastic | damped | damped and clamped; friction: none | Haff-Werner) times
// three integrator families: 18 kernels, the only place where that product is spelled out.
using AnyKernel = KernelVariant<ContactLaw<HertzElasticNormal, NoFriction>,
                                ContactLaw<HertzDampedNormal<false>, NoFriction>,
                                ContactLaw<HertzDampedNormal<true>, NoFriction>,
                                ContactLaw<HertzElasticNormal, HaffWernerFriction>,
                                ContactLaw<HertzDampedNormal<false>, HaffWernerFriction>,
                                ContactLaw<HertzDampedNormal<true>, HaffWernerFriction>>::type;

template <class Law>
AnyKernel kernel_for_law(const Law& law, const Scene& s, BedDiscs bed, const ForceSetup& setup) {
  ChuteForces<Law> forces(law, std::move(bed), setup);
  switch (s.integration.integrator) {
    case IntegratorKind::gear_3_16:
      return Kernel<Law, GearPredictorCorrector<Law::uses_rotation>>{std::move(forces), GearPredictorCorrector<Law::uses_rotation>(3.0 / 16.0)};
    case IntegratorKind::gear_3_20:
      return Kernel<Law, GearPredictorCorrector<Law::uses_rotation>>{std::move(forces), GearPredictorCorrector<Law::uses_rotation>(3.0 / 20.0)};
    case IntegratorKind::verlet_exact_damping:
      return Kernel<Law, VerletExactDamping<Law::uses_rotation>>{std::move(forces), {}};
    case IntegratorKind::velocity_verlet:
      break;
  }
  return Kernel<Law, VelocityVerlet<Law::uses_rotation>>{std::move(forces), {}};
}

// The one place where scene switches become types.
AnyKernel make_kernel(const Scene& s, BedDiscs bed, const ForceSetup& setup) {
  using Normal = std::variant<HertzElasticNormal, HertzDampedNormal<false>, HertzDampedNormal<true>>;
  using Friction = std::variant<NoFriction, HaffWernerFriction>;
  const Normal normal = !s.effects.normal_damping       ? Normal{HertzElasticNormal{s.contact.k_N}}
                        : s.effects.clamp_normal_force ? Normal{HertzDampedNormal<true>{s.contact.k_N, s.contact.gamma_N}}
                                                       : Normal{HertzDampedNormal<false>{s.contact.k_N, s.contact.gamma_N}};
  const Friction friction = s.effects.friction == FrictionLaw::haff_werner
                                ? Friction{HaffWernerFriction{s.contact.gamma_S, s.contact.mu}}
                                : Friction{NoFriction{}};
  return std::visit(
      [&](const auto& n, const auto& f) {
        using Law = ContactLaw<std::decay_t<decltype(n)>, std::decay_t<decltype(f)>>;
        return kernel_for_law(Law{n, f}, s, std::move(bed), setup);
      },
      normal, friction);
}

std::string describe_effects(const Scene& s) {
  const bool friction = s.effects.friction == FrictionLaw::haff_werner;
  std::string e = s.effects.normal_damping ? "normal=hertz+linear-damping" : "normal=hertz";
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
  // Eqs. 1-2 with the flow towards -x (MODEL.md): g = -|g| (sin alpha, cos alpha).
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

namespace {

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buf;
}

// Views of the engine's own material and bed arrays: no copy when the file is created.
StaticDataView static_data(const Engine& engine, const Scene& s) {
  StaticDataView f;
  const Discs& d = engine.discs();
  f.flow_radius = d.radius;
  f.flow_mass = d.mass;
  f.flow_inertia = d.inertia;
  f.bed_x = engine.chute().bed.x;
  f.bed_y = engine.chute().bed.y;
  f.bed_radius = engine.chute().bed.radius;
  f.bed_type = to_string(s.bed.type);
  return f;
}

FrameView frame_of(const Engine& engine) {
  const Discs& d = engine.discs();
  FrameView v;
  v.step = engine.step();
  v.time = engine.time();
  v.n = d.size();
  v.x = d.x.data();
  v.y = d.y.data();
  v.image = d.image.data();
  v.vx = d.vx.data();
  v.vy = d.vy.data();
  v.omega = d.omega.data();
  return v;
}

long next_multiple(long step, long interval) {
  return interval > 0 ? (step / interval + 1) * interval : std::numeric_limits<long>::max();
}

}  // namespace

namespace {

RunMetadata metadata_of(const LoadedScene& loaded, const Engine& engine) {
  const Scene& s = loaded.scene;
  RunMetadata meta;
  meta.program_version = kProgramVersion;
  meta.scene_path = loaded.source_path;
  meta.scene_yaml_verbatim = loaded.verbatim_yaml;
  meta.scene_yaml_resolved = loaded.resolved_yaml;
  meta.overrides = loaded.overrides;
  meta.integrator = to_string(s.integration.integrator);
  meta.effect_set = engine.effect_set();
  meta.kernel = engine.kernel_name();
  meta.dt = s.integration.dt;
  meta.chute_length = engine.chute().length;
  meta.angle_deg = s.chute.angle_deg;
  meta.gravity = s.effects.gravity ? s.chute.gravity : 0.0;
  meta.created_utc = utc_now();
  return meta;
}

std::string describe_trip(const GuardTrip& t, const Scene& s) {
  std::string who;
  for (auto p : t.particles) who += (who.empty() ? " disc " : " and disc ") + std::to_string(p);
  char buf[256];
  if (t.guard == "overlap")
    std::snprintf(buf, sizeof buf, "overlap of%s reached %.3g of the smaller radius (guards.max_overlap = %g)",
                  who.c_str(), t.value, t.limit);
  else if (t.guard == "step length")
    std::snprintf(buf, sizeof buf, "%s moved %.3g radii in one step (guards.max_step_fraction = %g)",
                  who.c_str() + 1, t.value, t.limit);
  else if (t.guard == "energy balance")
    std::snprintf(buf, sizeof buf,
                  "the energy balance is off by %.3g of the energy in play (guards.max_energy_residual = %g): "
                  "the integration creates energy",
                  t.value, t.limit);
  else if (t.guard == "below the bed")
    std::snprintf(buf, sizeof buf, "%s went below the bed's centre line (y = %.3g m): it tunnelled through", who.c_str() + 1,
                  t.value);
  else
    std::snprintf(buf, sizeof buf, "the state became non-finite (numerical blow-up)");
  return "guard '" + t.guard + "' at step " + std::to_string(t.step) + ": " + buf +
         "; try a smaller integration.dt (gamma_N dt = " + std::to_string(s.contact.gamma_N * s.integration.dt) +
         "; limits per integrator: docs/accuracy.md), effects.clamp_normal_force: true, or integrator "
         "verlet-exact-damping";
}

// What advance_to_end carries from chunk to chunk besides the engine; a checkpoint holds it
// too, so a resumed run goes on as the uninterrupted one would.
struct LoopState {
  // Step of the last state that passed every guard. The state itself (what /failure shows) is
  // in the file, not in memory (RunWriter::write_last_good): a copy would cost 44 B per disc.
  long last_good_step = 0;
  double energy_limit = INFINITY;  // guards.max_energy_residual, infinite once warned about
  double initial_total = NAN;      // E(0) of the energy balance, from the first energy sample
  std::vector<std::string> warnings;
  std::chrono::steady_clock::time_point timer_start{};  // when the stepping began (after step 0's output)
};

LoopState fresh_loop_state(const Engine& engine, const Scene& s) {
  LoopState loop;
  loop.last_good_step = engine.step();
  loop.energy_limit = s.guards.max_energy_residual;
  return loop;
}

// ----- checkpoints: the engine's state and the loop's, as named arrays and scalars -------------

NamedArray view_of(const char* name, const std::vector<double>& v) { return {name, {}, std::span<const double>(v)}; }
NamedArray view_of(const char* name, const std::vector<std::int32_t>& v) {
  return {name, {}, {}, std::span<const std::int32_t>(v)};
}

// Views of the engine's arrays, nothing copied: valid until the engine steps again, which is
// all write_checkpoint needs. The last good state is the checkpoint's own (advance_to_end).
CheckpointRecord checkpoint_of(const Engine& engine, const LoopState& loop) {
  const EngineState e = engine.state_views();
  CheckpointRecord r;
  r.step = e.step;
  const Discs& d = engine.discs();
  r.arrays = {view_of("x", d.x),   view_of("y", d.y),   view_of("image", d.image), view_of("vx", d.vx),
              view_of("vy", d.vy), view_of("omega", d.omega), view_of("fx", d.fx), view_of("fy", d.fy),
              view_of("torque", d.torque), view_of("neighbour_x0", engine.neighbour_origin_x()),
              view_of("neighbour_y0", engine.neighbour_origin_y())};
  for (const NamedArray& a : e.integrator) r.arrays.push_back(a);  // after the fixed names, in order
  r.scalars = {{"dissipated_normal", e.ledger.normal},
               {"dissipated_tangential", e.ledger.tangential},
               {"last_power_normal", e.ledger.last_power_normal},
               {"last_power_tangential", e.ledger.last_power_tangential},
               {"guard_max_overlap", e.limits.max_overlap},
               {"guard_max_step_fraction", e.limits.max_step_fraction},
               {"guard_bed_below", e.limits.bed_below ? 1.0 : 0.0},
               {"energy_limit", loop.energy_limit},
               {"initial_total", loop.initial_total}};
  r.warnings = loop.warnings;
  return r;
}

// Splits a checkpoint back into the engine's state and the loop's, moving its arrays (at 10^6
// discs a copy would cost 190 MB more at the resume's peak); `material` gives the discs' radius,
// mass and inertia (from the file's static data). Throws IoError if anything is missing.
std::pair<EngineState, LoopState> states_of(CheckpointRecord&& r, Discs&& material, const std::string& path) {
  auto missing = [&](const std::string& name) {
    return IoError(path + ": checkpoint at step " + std::to_string(r.step) + " lacks " + name);
  };
  auto take = [&](const std::string& name) -> std::vector<double> {
    for (NamedArray& a : r.arrays)
      if (a.name == name) return std::move(a.values);
    throw missing("array " + name);
  };
  auto images = [&](const std::string& name) {
    const std::vector<double>& v = take(name);
    return std::vector<std::int32_t>(v.begin(), v.end());
  };
  auto scalar = [&](const std::string& name) {
    for (const auto& [key, v] : r.scalars)
      if (key == name) return v;
    throw missing("scalar " + name);
  };
  EngineState e;
  e.step = r.step;
  const std::size_t n = material.radius.size();
  e.discs.radius = std::move(material.radius), e.discs.mass = std::move(material.mass);
  e.discs.inertia = std::move(material.inertia);
  e.discs.x = take("x"), e.discs.y = take("y"), e.discs.image = images("image");
  e.discs.vx = take("vx"), e.discs.vy = take("vy"), e.discs.omega = take("omega");
  e.discs.fx = take("fx"), e.discs.fy = take("fy"), e.discs.torque = take("torque");
  e.neighbour_x0 = take("neighbour_x0"), e.neighbour_y0 = take("neighbour_y0");
  for (NamedArray& a : r.arrays)
    if (a.name.rfind("gear_", 0) == 0) e.integrator.push_back(std::move(a));
  e.ledger = {scalar("dissipated_normal"), scalar("dissipated_tangential"), scalar("last_power_normal"),
              scalar("last_power_tangential")};
  e.limits = {scalar("guard_max_overlap"), scalar("guard_max_step_fraction"), scalar("guard_bed_below") != 0};
  LoopState loop;
  loop.last_good_step = r.step;  // the checkpoint's state passed every guard (advance_to_end)
  loop.energy_limit = scalar("energy_limit");
  loop.initial_total = scalar("initial_total");
  loop.warnings = r.warnings;
  for (const auto* v : {&e.discs.x, &e.discs.y, &e.discs.vx, &e.discs.vy, &e.discs.omega, &e.discs.fx, &e.discs.fy,
                        &e.discs.torque})
    if (v->size() != n) throw missing("arrays of " + std::to_string(n) + " discs");
  return {std::move(e), std::move(loop)};
}

// Steps the engine to the scene's end in chunks that stop at every output, flush and check
// event. Guards are checked by the kernel after every step; the file keeps a state that passed
// them, taken at the start, at every checkpoint and at least every other chunk, so a failure can
// be written with it. Every flush writes a checkpoint, and so does a stop by signal. `fresh`: the
// run starts here (records step 0); otherwise it resumes a checkpoint whose rows are already in
// the file. Returns "completed" or "interrupted"; throws NumericalFailure after recording a
// stopping guard in the file.
std::string advance_to_end(Engine& engine, RunWriter& writer, const Scene& s, const RunOptions& options,
                           Observers& observers, LoopState& loop, bool fresh) {
  const long total = s.integration.steps;
  const long energy_every = s.output.energy_interval;
  const long frame_every = s.output.trajectory_interval;
  const long flush_every = s.output.flush_interval;
  constexpr long kCheckChunk = 200;  // steps between snapshots, clock and stop-flag checks
  // A tripped guard either stops the run (writing /failure) or, with guards.on_trip: warn, is
  // said once and turned off for the rest of the run.
  auto handle = [&](const GuardTrip& trip) {
    const std::string msg = describe_trip(trip, s);
    if (s.guards.on_trip == GuardAction::stop || trip.guard == "non-finite state") {
      writer.write_failure({trip.step, trip.guard, trip.particles, trip.value, trip.limit, msg});
      if (const auto regime = observers.regime(s.integration.dt)) writer.write_regime(*regime);
      writer.write_run_status("numerical_failure", loop.last_good_step, msg);
      writer.close();
      throw NumericalFailure(trip.step, msg);
    }
    loop.warnings.push_back(msg);
    if (options.warn) options.warn(msg);
    GuardLimits& limits = engine.guard_limits();
    if (trip.guard == "overlap") limits.max_overlap = INFINITY;
    if (trip.guard == "step length") limits.max_step_fraction = INFINITY;
    if (trip.guard == "below the bed") limits.bed_below = false;
    if (trip.guard == "energy balance") loop.energy_limit = INFINITY;
    engine.clear_trip();
  };
  bool steady_stop = false;
  auto record = [&] {
    const long step = engine.step();
    if (energy_every > 0 && step % energy_every == 0) {
      const EnergySample e = engine.energy();
      writer.append_energy(e);
      steady_stop = observers.on_energy(e) || steady_stop;
      // MODEL.md's balance: an unstable step creates energy. Against the energy in play, so a
      // run without dissipation (an elastic box) is judged by its kinetic energy instead.
      if (std::isnan(loop.initial_total)) loop.initial_total = e.total();
      const double in_play = e.dissipated_normal + e.dissipated_tangential + e.kinetic_translational +
                             e.kinetic_rotational + e.elastic;
      const double residual = std::abs(e.total() - loop.initial_total);
      if (residual > loop.energy_limit * in_play && in_play > 0)
        handle({step, "energy balance", {}, residual / in_play, loop.energy_limit});
    }
    if (frame_every > 0 && step % frame_every == 0) writer.append_frame(frame_of(engine));
    observers.observe(engine.discs(), step, engine.time(), writer);
  };
  auto stop_requested = [&] {
    return (options.stop_requested && options.stop_requested->load()) ||
           (options.stop_at_step >= 0 && engine.step() >= options.stop_at_step);
  };
  // The state the engine holds now passed every guard: the file keeps it for /failure.
  auto keep_as_last_good = [&] {
    writer.write_last_good(frame_of(engine));
    loop.last_good_step = engine.step();
  };
  if (fresh) record();
  keep_as_last_good();  // step 0, or the checkpoint resumed from (so both runs agree from here)
  if (fresh) writer.write_checkpoint(checkpoint_of(engine, loop));
  auto last_progress = std::chrono::steady_clock::now();
  loop.timer_start = last_progress;  // the step rate counts the loop, not the start-up
  while (engine.step() < total) {
    const long now = engine.step();
    const long next = std::min({total, next_multiple(now, energy_every), next_multiple(now, frame_every),
                                next_multiple(now, flush_every), observers.next_due(now), now + kCheckChunk});
    engine.advance(next - now);
    if (const GuardTrip trip = engine.trip(); trip.tripped()) {
      handle(trip);
      continue;  // warned: the chunk stopped early, resume it
    }
    record();
    const bool stopping = stop_requested() && engine.step() < total;
    // A finished run needs no checkpoint (nothing is left to resume); at 10^6 discs one costs as
    // much as a few hundred steps.
    const bool checkpoint = (engine.step() % flush_every == 0 && engine.step() < total) || stopping;
    // A checkpoint's state is the last good one too (a run resumed from it starts so); between
    // checkpoints it is renewed so that it is < 2 chunks old. After the last step none is needed.
    if (checkpoint || (engine.step() < total && engine.step() - loop.last_good_step >= kCheckChunk))
      keep_as_last_good();
    if (checkpoint)
      writer.write_checkpoint(checkpoint_of(engine, loop));
    else if (engine.step() % flush_every == 0)
      writer.flush();
    const auto wall = std::chrono::steady_clock::now();
    if (options.progress && wall - last_progress > std::chrono::milliseconds(500)) {
      options.progress(engine.step(), total);
      last_progress = wall;
    }
    if (stopping) return "interrupted";
    if (steady_stop) return "steady_state";
  }
  return "completed";
}

// Runs the loop and records how it ended (shared by a fresh run and a resumed one).
RunSummary finish_run(Engine& engine, RunWriter& writer, const Scene& s, const RunOptions& options, LoopState& loop,
                      Observers& observers, bool fresh, const std::string& note) {
  const auto t0 = std::chrono::steady_clock::now();
  RunSummary summary;
  summary.kernel = engine.kernel_name();
  summary.first_step = engine.step();
  summary.total_steps = s.integration.steps;
  summary.particles = engine.discs().size();
  try {
    if (fresh) observers.begin(writer);
    summary.status = advance_to_end(engine, writer, s, options, observers, loop, fresh);
    std::string message = summary.status == "completed" ? "ran all " + std::to_string(s.integration.steps) + " steps"
                          : summary.status == "steady_state"
                              ? "stopped at the steady state (regime.stop_at_steady) after step " +
                                    std::to_string(engine.step())
                              : "stopped by a signal after step " + std::to_string(engine.step());
    if (const auto regime = observers.regime(s.integration.dt)) writer.write_regime(*regime);
    message += note;
    for (const std::string& w : loop.warnings) message += "; warning: " + w;
    writer.write_run_status(summary.status, engine.step(), message);
    writer.close();
  } catch (const IoError& e) {
    try {  // best effort: a full disk may still take the few bytes of the status
      writer.write_run_status("io_failure", engine.step(), e.what());
      writer.close();
    } catch (const IoError&) {
    }
    throw;
  }
  summary.steps_done = engine.step();
  summary.max_overlap_ratio = engine.max_overlap_ratio();
  summary.neighbour_builds = engine.neighbour_builds();
  summary.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - std::max(t0, loop.timer_start)).count();
  return summary;
}

// Rows of a series sampled every `interval` steps from step 0 that a checkpoint at `step`
// needs, or -1 when the file does not hold them all (a kill between the rows and the flush).
long rows_needed(const std::vector<long>& steps, long interval, long step) {
  if (interval <= 0) return 0;
  const long rows = step / interval + 1;
  if (static_cast<long>(steps.size()) < rows || steps[static_cast<std::size_t>(rows - 1)] != (rows - 1) * interval)
    return -1;
  return rows;
}

}  // namespace

RunSummary run_scene(const LoadedScene& loaded, const RunOptions& options) {
  Engine engine = make_engine(loaded.scene);  // scene errors surface before the output file exists
  engine.set_threads(options.threads);
  Observers observers(loaded.scene, engine.chute().length, engine.discs().size());
  RunMetadata meta = metadata_of(loaded, engine);
  meta.observables = observers.describe();
  meta.threads = engine.threads();
  auto writer = RunWriter::create(options.output_path, options.overwrite, meta, static_data(engine, loaded.scene));
  LoopState loop = fresh_loop_state(engine, loaded.scene);
  RunSummary summary = finish_run(engine, *writer, loaded.scene, options, loop, observers, true, "");
  summary.output_path = options.output_path;
  return summary;
}

RunSummary resume_run(const std::string& path, const RunOptions& options) {
  StoredRun stored = read_stored_run(path);
  if (stored.status == "completed")
    throw UsageError(path + ": the run already completed (" + stored.message + "); nothing to resume");
  if (stored.status == "numerical_failure")
    throw UsageError(path + ": the run stopped with a numerical failure, which a resume would repeat: " +
                     stored.message);
  const std::string no_checkpoint = path + ": no complete checkpoint to resume from (the run stopped before its "
                                           "first flush, or the file predates checkpoints); run the scene again";
  if (stored.checkpoints.empty()) throw UsageError(no_checkpoint);
  const LoadedScene loaded = load_scene_text(stored.scene_yaml_resolved, path + ": /parameters/scene_resolved_yaml");
  const Scene& s = loaded.scene;
  Observers observers(s, 1.0, 0);
  if (observers.describe() != "none")
    throw UsageError(path + ": the scene has observers (" + observers.describe() +
                     ") whose state a checkpoint does not carry yet; a resumed run would restart them, so run the "
                     "scene again instead");
  // The bed is not stored as state: it is rebuilt from the scene (the rough one from its seed)
  // and must come out bit for bit as the file has it.
  Chute chute = build_chute(s);
  if (chute.length != stored.chute_length || chute.bed.x != stored.bed_x || chute.bed.y != stored.bed_y ||
      chute.bed.radius != stored.bed_radius)
    throw IoError(path + ": the bed rebuilt from the stored scene differs from the file's (written by another "
                         "version of chute-sim?); the run cannot continue bit for bit");
  CheckpointRecord* from = nullptr;
  long energy_rows = 0, frame_rows = 0;
  for (CheckpointRecord& c : stored.checkpoints) {
    energy_rows = rows_needed(stored.energy_steps, s.output.energy_interval, c.step);
    frame_rows = rows_needed(stored.frame_steps, s.output.trajectory_interval, c.step);
    if (energy_rows >= 0 && frame_rows >= 0 && c.step <= s.integration.steps) {
      from = &c;
      break;
    }
  }
  if (from == nullptr) throw UsageError(no_checkpoint);
  Discs material;
  material.radius = std::move(stored.flow_radius), material.mass = std::move(stored.flow_mass);
  material.inertia = std::move(stored.flow_inertia);
  // The newest slot's arrays, when the resume falls back to the older one, would only hold
  // memory for the whole run (190 MB at 10^6 Gear discs).
  for (CheckpointRecord& c : stored.checkpoints)
    if (&c != from) c.arrays = {};
  const int slot = from->slot;
  const long from_step = from->step;
  auto [engine_state, loop] = states_of(from->arrays.empty() ? read_checkpoint(path, *from) : std::move(*from),
                                        std::move(material), path);
  // Built at the checkpoint's positions, so the first force evaluation (and the split method's
  // contact list) is the one the interrupted run had; then every carried value is moved in.
  Engine engine(s, std::move(chute), engine_state.discs);
  engine.restore(std::move(engine_state));
  engine.set_threads(options.threads);
  auto writer = RunWriter::reopen(path, static_cast<std::size_t>(energy_rows), static_cast<std::size_t>(frame_rows),
                                  slot);
  RunSummary summary = finish_run(engine, *writer, s, options, loop, observers, false,
                                  "; resumed from the checkpoint at step " + std::to_string(from_step));
  summary.output_path = path;
  return summary;
}

}  // namespace chute
