#pragma once
// The engine: one kernel per (contact law x integrator), chosen once from the scene.
// advance(n) runs n steps inside the chosen kernel, so the hot loop never branches on effects.

#include <memory>
#include <string>
#include <vector>

#include "setup/bed.hpp"
#include "core/contacts.hpp"
#include "core/discs.hpp"
#include "core/kinds.hpp"
#include "core/records.hpp"
#include "core/scene.hpp"

namespace chute {

// Cumulative energy ledger of docs/model.md: T + T_r + E_el + U + dissipated is conserved by the
// exact dynamics, so its drift measures the integration error.
struct DissipationLedger {
  double normal = 0, tangential = 0;
  double last_power_normal = 0, last_power_tangential = 0;
};

// Limits the kernel checks after every step (scene key guards.*); an infinite limit is off.
struct GuardLimits {
  double max_overlap = 1.0;        // overlap / smaller radius
  double max_step_fraction = 0.5;  // |v| dt / r
  bool bed_below = false;          // a bed (or wall) on y = 0: no centre may go below it
};

// The first guard that tripped, at which step, on which discs.
struct GuardTrip {
  long step = -1;  // -1: nothing tripped
  Guard guard = Guard::non_finite_state;
  std::vector<std::int64_t> particles;
  double value = 0, limit = 0;
  bool tripped() const { return step >= 0; }
};

// The engine's whole dynamic state after a step: restoring it into an engine built from the
// same scene continues the run bit for bit (checkpoints, run --resume).
struct EngineState {
  long step = 0;
  Discs discs;                         // positions, images, velocities, spins and the last forces
  std::vector<NamedArray> integrator;  // what the integrator carries between steps
  DissipationLedger ledger;
  GuardLimits limits;                  // as possibly relaxed by guards.on_trip: warn
  // Positions the neighbour list was built at: rebuilt from them, the list (and so the order
  // in which contact forces are summed) is the one the interrupted run had.
  std::vector<double> neighbour_x0, neighbour_y0;
  // The tangential springs' stretches (laws with history): (i, partner, stretch) triples, see
  // ChuteForces::contact_history.
  std::vector<double> contact_history;
};

class KernelBase;  // run/kernels.hpp

class Engine {
 public:
  Engine(const Scene& scene, Chute chute, Discs discs);
  ~Engine();
  Engine(Engine&&) noexcept;

  // Runs up to `steps` steps; stops early, right after the step at which a guard trips.
  void advance(long steps);
  const GuardTrip& trip() const { return trip_; }
  void clear_trip() { trip_ = {}; }
  GuardLimits& guard_limits() { return limits_; }
  // Threads for the pair forces of the Gear and Verlet kernels; results are identical for any count.
  // threaded_from: the fewest discs for which the threads are used (ChuteForces::set_threads);
  // tests lower it.
  void set_threads(int threads, std::size_t threaded_from = kThreadedFromDiscs);
  int threads() const { return threads_; }

  // What a checkpoint needs besides discs() and neighbour_origin_*(): the integrator's arrays
  // as views (valid until the next step), the ledger and the guard limits; no copy of the state.
  EngineState state_views() const;
  bool has_contact_history() const;  // the law keeps tangential springs (EngineState::contact_history)
  const std::vector<double>& neighbour_origin_x() const;
  const std::vector<double>& neighbour_origin_y() const;
  // Throws std::invalid_argument when the state does not fit this engine's discs or kernel.
  void restore(EngineState&& state);  // moves the state's arrays in

  long step() const { return step_; }
  double time() const { return static_cast<double>(step_) * dt_; }
  double dt() const { return dt_; }
  const Discs& discs() const { return discs_; }
  const Chute& chute() const { return chute_; }
  EnergySample energy();
  // The touching contacts of the current state with their forces (ChuteForces::collect_contacts).
  void contacts(ContactList& out);
  // The same for another state of this engine's discs (same count and materials): the
  // coarse-graining of a stored run's frames, with an engine made for it that does not step.
  // A law with tangential springs has no stretches for such a state: std::logic_error.
  void contacts_of(const Discs& state, ContactList& out);
  const DissipationLedger& ledger() const { return ledger_; }
  double max_overlap_ratio() const;  // at the last force evaluation
  std::size_t occupied_cells() const;  // of the cell list at the last force evaluation
  long neighbour_builds() const;       // neighbour-list builds since the engine was made
  bool state_is_finite() const;

  std::string kernel_name() const;  // e.g. "gear-pc(3/16) x hertz-damped+haff-werner x uniform-discs"
  std::string effect_set() const;   // human-readable list of the terms that exist

 private:
  std::unique_ptr<KernelBase> kernel_;
  Chute chute_;
  Discs discs_;
  DissipationLedger ledger_;
  GuardLimits limits_;
  GuardTrip trip_;
  double dt_;
  double gravity_x_, gravity_y_;
  long step_ = 0;
  int threads_ = 1;
  std::string effect_set_;
};

// Builds the chute and the initial discs of a scene (throws SceneError / IoError).
Engine make_engine(const Scene& scene);

}  // namespace chute
