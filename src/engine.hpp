#pragma once
// The engine: one kernel per (contact law x integrator), chosen once from the scene.
// advance(n) runs n steps inside the chosen kernel, so the hot loop never branches on effects.

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "bed.hpp"
#include "discs.hpp"
#include "hdf5_io.hpp"
#include "scene.hpp"

namespace chute {

// Cumulative energy ledger of MODEL.md: T + T_r + E_el + U + dissipated is conserved by the
// exact dynamics, so its drift measures the integration error.
struct DissipationLedger {
  double normal = 0, tangential = 0;
  double last_power_normal = 0, last_power_tangential = 0;
  double worst_overlap_ratio = 0;  // largest xi / r over the steps since the last health check
};

class Engine {
 public:
  Engine(const Scene& scene, Chute chute, Discs discs);
  ~Engine();
  Engine(Engine&&) noexcept;

  void advance(long steps);

  long step() const { return step_; }
  double time() const { return static_cast<double>(step_) * dt_; }
  double dt() const { return dt_; }
  const Discs& discs() const { return discs_; }
  const Chute& chute() const { return chute_; }
  EnergySample energy();
  const DissipationLedger& ledger() const { return ledger_; }
  double max_overlap_ratio() const;  // at the last force evaluation
  bool state_is_finite() const;
  // Empty when the state is physical; otherwise which guard tripped and what to change.
  // Guards: non-finite state; an overlap deeper than the smaller radius (discs pushed through
  // each other); a disc moving more than half its radius per step (collisions unresolved).
  std::string check_health();

  std::string kernel_name() const;  // e.g. "gear-pc(3/16) x hertz-damped+haff-werner"
  std::string effect_set() const;   // human-readable list of the terms that exist

 private:
  struct KernelHolder;
  std::unique_ptr<KernelHolder> kernel_;
  Chute chute_;
  Discs discs_;
  DissipationLedger ledger_;
  double dt_;
  double gravity_x_, gravity_y_;
  long step_ = 0;
  std::string effect_set_;
};

// Builds the chute and the initial discs of a scene (throws SceneError / IoError).
Engine make_engine(const Scene& scene);

struct RunOptions {
  std::string output_path;
  bool overwrite = false;
  // Called about twice a second of wall time with (step, total steps).
  std::function<void(long, long)> progress;
  const std::atomic<bool>* stop_requested = nullptr;  // set by SIGINT/SIGTERM
};

struct RunSummary {
  long steps_done = 0;
  double wall_seconds = 0;
  std::string status;  // completed | interrupted
  std::string kernel;
  std::string output_path;
  double max_overlap_ratio = 0;
};

// Runs a loaded scene to its end, writing the HDF5 file. Throws SceneError (before any output
// is created), IoError, NumericalFailure (the file then holds everything up to the failure).
RunSummary run_scene(const LoadedScene& loaded, const RunOptions& options);

}  // namespace chute
