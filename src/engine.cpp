#include "engine.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <ctime>
#include <variant>

#include "chute_forces.hpp"
#include "errors.hpp"
#include "initial_state.hpp"
#include "integrators.hpp"
#include "observers.hpp"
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
    return integrator_name + " x " + Law::name();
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
    for (long s = 0; s < steps; ++s) {
      integrator.step(d, forces, dt, length);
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
      // Guards on the state the force evaluation saw (for Gear, the predicted one).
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
        trip = {first_step + s + 1, "step length", disc(t.fastest), std::sqrt(t.max_speed_per_radius_sq) * dt,
                limits.max_step_fraction};
      } else if (limits.bed_below && t.lowest_height < 0) {
        trip = {first_step + s + 1, "below the bed", disc(t.lowest), t.lowest_height, 0};
      }
      if (trip.tripped()) return s + 1;
    }
    return steps;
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

StaticData static_data(const Engine& engine, const Scene& s) {
  StaticData f;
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

FrameView frame_of_discs(const Discs& d, long step, double time) {
  FrameView v;
  v.step = step;
  v.time = time;
  v.n = d.size();
  v.x = d.x.data();
  v.y = d.y.data();
  v.image = d.image.data();
  v.vx = d.vx.data();
  v.vy = d.vy.data();
  v.omega = d.omega.data();
  return v;
}

FrameView frame_of(const Engine& engine) { return frame_of_discs(engine.discs(), engine.step(), engine.time()); }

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

// Steps the engine to the scene's end in chunks that stop at every output, flush and check
// event. Guards are checked by the kernel after every step; the state that passed the last
// chunk is kept so a failure can be written with it. Returns "completed" or "interrupted";
// throws NumericalFailure after recording a stopping guard in the file.
std::string advance_to_end(Engine& engine, RunWriter& writer, const Scene& s, const RunOptions& options,
                           Observers& observers, std::vector<std::string>& warnings) {
  const long total = s.integration.steps;
  const long energy_every = s.output.energy_interval;
  const long frame_every = s.output.trajectory_interval;
  const long flush_every = s.output.flush_interval;
  constexpr long kCheckChunk = 200;  // steps between snapshots, clock and stop-flag checks
  Discs last_good = engine.discs();
  long last_good_step = engine.step();
  double energy_limit = s.guards.max_energy_residual;
  double initial_total = NAN;
  // A tripped guard either stops the run (writing /failure) or, with guards.on_trip: warn, is
  // said once and turned off for the rest of the run.
  auto handle = [&](const GuardTrip& trip) {
    const std::string msg = describe_trip(trip, s);
    if (s.guards.on_trip == GuardAction::stop || trip.guard == "non-finite state") {
      FailureRecord failure{trip.step, trip.guard, trip.particles, trip.value, trip.limit, msg,
                            frame_of_discs(last_good, last_good_step, static_cast<double>(last_good_step) * s.integration.dt)};
      writer.write_failure(failure);
      if (const auto regime = observers.regime(s.integration.dt)) writer.write_regime(*regime);
      writer.write_run_status("numerical_failure", last_good_step, msg);
      writer.close();
      throw NumericalFailure(trip.step, msg);
    }
    warnings.push_back(msg);
    if (options.warn) options.warn(msg);
    GuardLimits& limits = engine.guard_limits();
    if (trip.guard == "overlap") limits.max_overlap = INFINITY;
    if (trip.guard == "step length") limits.max_step_fraction = INFINITY;
    if (trip.guard == "below the bed") limits.bed_below = false;
    if (trip.guard == "energy balance") energy_limit = INFINITY;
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
      if (std::isnan(initial_total)) initial_total = e.total();
      const double in_play = e.dissipated_normal + e.dissipated_tangential + e.kinetic_translational +
                             e.kinetic_rotational + e.elastic;
      const double residual = std::abs(e.total() - initial_total);
      if (residual > energy_limit * in_play && in_play > 0)
        handle({step, "energy balance", {}, residual / in_play, energy_limit});
    }
    if (frame_every > 0 && step % frame_every == 0) writer.append_frame(frame_of(engine));
    observers.observe(engine.discs(), step, engine.time(), writer);
  };
  record();
  writer.flush();
  auto last_progress = std::chrono::steady_clock::now();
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
    if (engine.step() - last_good_step >= kCheckChunk) {  // so the snapshot is < 2 chunks old
      last_good = engine.discs();
      last_good_step = engine.step();
    }
    if (engine.step() % flush_every == 0) writer.flush();
    const auto wall = std::chrono::steady_clock::now();
    if (options.progress && wall - last_progress > std::chrono::milliseconds(500)) {
      options.progress(engine.step(), total);
      last_progress = wall;
    }
    if (options.stop_requested && options.stop_requested->load()) return "interrupted";
    if (steady_stop) return "steady_state";
  }
  return "completed";
}

}  // namespace

RunSummary run_scene(const LoadedScene& loaded, const RunOptions& options) {
  Engine engine = make_engine(loaded.scene);  // scene errors surface before the output file exists
  engine.set_threads(options.threads);
  const auto t0 = std::chrono::steady_clock::now();
  Observers observers(loaded.scene, engine.chute().length, engine.discs().size());
  RunMetadata meta = metadata_of(loaded, engine);
  meta.observables = observers.describe();
  meta.threads = engine.threads();
  auto writer = RunWriter::create(options.output_path, options.overwrite, meta, static_data(engine, loaded.scene));
  RunSummary summary;
  summary.kernel = engine.kernel_name();
  summary.output_path = options.output_path;
  try {
    observers.begin(*writer);
    std::vector<std::string> warnings;
    summary.status = advance_to_end(engine, *writer, loaded.scene, options, observers, warnings);
    std::string message = summary.status == "completed" ? "ran all " + std::to_string(loaded.scene.integration.steps) + " steps"
                          : summary.status == "steady_state"
                              ? "stopped at the steady state (regime.stop_at_steady) after step " +
                                    std::to_string(engine.step())
                              : "stopped by a signal after step " + std::to_string(engine.step());
    if (const auto regime = observers.regime(loaded.scene.integration.dt)) writer->write_regime(*regime);
    for (const std::string& w : warnings) message += "; warning: " + w;
    writer->write_run_status(summary.status, engine.step(), message);
    writer->close();
  } catch (const IoError& e) {
    try {  // best effort: a full disk may still take the few bytes of the status
      writer->write_run_status("io_failure", engine.step(), e.what());
      writer->close();
    } catch (const IoError&) {
    }
    throw;
  }
  summary.steps_done = engine.step();
  summary.max_overlap_ratio = engine.max_overlap_ratio();
  summary.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace chute
