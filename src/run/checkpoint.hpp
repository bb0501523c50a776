#pragma once
// A checkpoint: the engine's state and the run loop's, as named arrays and scalars, so that a
// run resumed from it writes exactly the bytes the uninterrupted run writes.

#include <chrono>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "io/run_writer.hpp"
#include "run/engine.hpp"

namespace chute {

// What advance_to_end carries from chunk to chunk besides the engine; a checkpoint holds it
// too, so a resumed run goes on as the uninterrupted one would.
struct LoopState {
  // Step of the last state that passed every guard. The state itself (what /failure shows) is
  // in the file, not in memory (RunWriter::write_last_good): a copy would cost 44 B per disc.
  long last_good_step = 0;
  double energy_limit = INFINITY;  // guards.max_energy_residual, infinite once warned about
  double initial_total = NAN;      // E(0) of the energy balance, from the first energy sample
  std::vector<std::string> warnings;
  std::string scene_resolved_yaml;  // the scene the run's state belongs to, kept with each checkpoint
  std::chrono::steady_clock::time_point timer_start{};  // when the stepping began (after step 0's output)
};


LoopState fresh_loop_state(const Engine& engine, const Scene& s);

// Views of the engine's arrays, nothing copied: valid until the engine steps again, which is
// all write_checkpoint needs. The last good state is the checkpoint's own (advance_to_end).
CheckpointRecord checkpoint_of(const Engine& engine, const LoopState& loop);

// Splits a checkpoint back into the engine's state and the loop's, moving its arrays (at 10^6
// discs a copy would cost 190 MB more at the resume's peak); `material` gives the discs' radius,
// mass and inertia (from the file's static data). Throws IoError if anything is missing.
std::pair<EngineState, LoopState> states_of(CheckpointRecord&& r, Discs&& material, const std::string& path);

}  // namespace chute
