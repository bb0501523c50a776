#include "run/checkpoint.hpp"

#include "core/errors.hpp"

namespace chute {

LoopState fresh_loop_state(const Engine& engine, const Scene& s) {
  LoopState loop;
  loop.last_good_step = engine.step();
  loop.energy_limit = s.guards.max_energy_residual;
  return loop;
}

namespace {

NamedArray view_of(const char* name, const std::vector<double>& v) { return {name, {}, std::span<const double>(v)}; }
NamedArray view_of(const char* name, const std::vector<std::int32_t>& v) {
  return {name, {}, {}, std::span<const std::int32_t>(v)};
}

}  // namespace

CheckpointRecord checkpoint_of(const Engine& engine, const LoopState& loop) {
  EngineState e = engine.state_views();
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
  r.scene_resolved_yaml = loop.scene_resolved_yaml;
  r.has_contact_history = engine.has_contact_history();
  r.contact_history = std::move(e.contact_history);
  return r;
}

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
  e.contact_history = std::move(r.contact_history);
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
  loop.scene_resolved_yaml = r.scene_resolved_yaml;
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

}  // namespace chute
