#pragma once
// The engine: one kernel per (contact law x integrator), chosen once from the scene.
// advance(n) runs n steps inside the chosen kernel, so the hot loop never branches on effects.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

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
  std::string guard;
  std::vector<std::int64_t> particles;
  double value = 0, limit = 0;
  bool tripped() const { return step >= 0; }
};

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
  void set_threads(int threads);
  int threads() const { return threads_; }

  long step() const { return step_; }
  double time() const { return static_cast<double>(step_) * dt_; }
  double dt() const { return dt_; }
  const Discs& discs() const { return discs_; }
  const Chute& chute() const { return chute_; }
  EnergySample energy();
  const DissipationLedger& ledger() const { return ledger_; }
  double max_overlap_ratio() const;  // at the last force evaluation
  bool state_is_finite() const;

  std::string kernel_name() const;  // e.g. "gear-pc(3/16) x hertz-damped+haff-werner"
  std::string effect_set() const;   // human-readable list of the terms that exist

 private:
  struct KernelHolder;
  std::unique_ptr<KernelHolder> kernel_;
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

struct RunOptions {
  std::string output_path;
  bool overwrite = false;
  // Called about twice a second of wall time with (step, total steps).
  std::function<void(long, long)> progress;
  // Called when a guard trips with guards.on_trip: warn.
  std::function<void(const std::string&)> warn;
  const std::atomic<bool>* stop_requested = nullptr;  // set by SIGINT/SIGTERM
  int threads = 1;  // OpenMP threads for the pair forces; the output does not depend on it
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
