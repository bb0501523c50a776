#pragma once
// Time integrators. Each is one type; `Rotation` is false for frictionless laws, and then the
// angular velocities are never read or written. A Force is any callable void(Discs&) that fills
// fx, fy (and torque when Rotation) from the current x, y, vx, vy, omega.

#include <array>
#include <span>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "core/discs.hpp"

namespace chute {

// prepare(i) for every disc (prepare(DiscLane) for an integrator whose state is interleaved),
// then the periodic wrap and the forces at the state that leaves: fused into the force
// evaluation's own pass over the discs when it has one (ChuteForces::evaluate), else as a loop
// of its own (any callable force, as in the tests).
template <class Force, class Prepare>
void evaluate_after(Discs& d, Force& force, double length, Prepare&& prepare,
                    std::span<const PreparedStream> prepare_streams = {}) {
  if constexpr (requires { force.evaluate(d, prepare, prepare_streams); }) {
    force.evaluate(d, prepare, prepare_streams);
  } else {
    for (std::size_t i = 0; i < d.size(); ++i) {
      if constexpr (std::is_invocable_v<Prepare&, DiscLane>)
        prepare(lane_of(i));
      else
        prepare(i);
      wrap_periodic(d.x[i], d.image[i], length);
    }
    force(d);
  }
}

// Calls body(mass_of, inertia_of) with the discs' masses and moments of inertia as the force
// evaluation has found them: one value shared by all discs when it says so (ChuteForces::
// uniform_discs, fixed for a run), else per disc. A force without that notion (tests) gets the
// arrays.
template <class Force, class Body>
auto with_materials(const Discs& d, const Force& force, Body&& body) {
  if constexpr (requires { force.uniform_discs(); force.uniform_mass(); force.uniform_inertia(); }) {
    if (force.uniform_discs()) return body(SharedByAll{force.uniform_mass()}, SharedByAll{force.uniform_inertia()});
  }
  return body(PerDisc{d.mass.data()}, PerDisc{d.inertia.data()});
}

// run() for an integrator whose steps take the materials as with_materials gives them: it
// calls Integrator::run_with(d, force, dt, length, steps, after_step, mass_of, inertia_of).
template <class Integrator>
struct RunWithMaterials {
  template <class Force, class AfterStep>
  long run(Discs& d, Force& force, double dt, double length, long steps, AfterStep&& after_step) {
    return with_materials(d, force, [&](auto mass, auto inertia) {
      return static_cast<Integrator&>(*this).run_with(d, force, dt, length, steps, after_step, mass, inertia);
    });
  }

  // One step: run() for a single step that nothing stops.
  template <class Force>
  void step(Discs& d, Force& force, double dt, double length) {
    run(d, force, dt, length, 1, [] { return false; });
  }
};

// Gear predictor-corrector in Nordsieck form (Allen & Tildesley, "Computer Simulation of
// Liquids", §3.2 and appendix E; the method the paper uses, §1): 6 values for translation
// (second-order ODE), 4 values for the angular velocity (first-order ODE w' = tau/I).
// The scaled values are r_k = dt^k/k! d^k r/dt^k. One force evaluation per step, at the
// predicted state, so velocity-dependent forces see the predicted velocity.
template <bool Rotation>
class GearPredictorCorrector : public RunWithMaterials<GearPredictorCorrector<Rotation>> {
  friend RunWithMaterials<GearPredictorCorrector>;
  // The carried values of a disc by their place in its group (DiscLane, discs.hpp): the scaled
  // derivatives x1..x5, y1..y5 and, with rotation, w1..w3, read by the pass as one stream.
  enum Field : std::size_t { X1, X2, X3, X4, X5, Y1, Y2, Y3, Y4, Y5, W1, W2, W3 };
  static constexpr std::size_t kFields = Rotation ? 13 : 10;
  struct alignas(64) Group {
    double v[kFields][kLanes];
  };
  static constexpr const char* kNames[13] = {"gear_x1", "gear_x2", "gear_x3", "gear_x4", "gear_x5",
                                             "gear_y1", "gear_y2", "gear_y3", "gear_y4", "gear_y5",
                                             "gear_w1", "gear_w2", "gear_w3"};

 public:
  // first_coefficient: 3/16 (Gear's value for position-dependent forces) or 3/20 (his
  // recommendation when forces depend on velocity).
  explicit GearPredictorCorrector(double first_coefficient)
      : translation_{first_coefficient, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0} {}

  static const char* name() { return "gear-pc"; }
  double first_coefficient() const { return translation_[0]; }

  template <class Force>
  void start(Discs& d, Force& force, double dt) {
    discs_ = d.size();
    groups_.assign((discs_ + kLanes - 1) / kLanes, Group{});
    force(d);
    const double h2 = 0.5 * dt * dt;
    for (std::size_t i = 0; i < discs_; ++i) {
      at(X1, i) = dt * d.vx[i];
      at(Y1, i) = dt * d.vy[i];
      at(X2, i) = h2 * d.fx[i] / d.mass[i];
      at(Y2, i) = h2 * d.fy[i] / d.mass[i];
      if constexpr (Rotation) at(W1, i) = dt * d.torque[i] / d.inertia[i];
    }
  }

  // Exact higher time derivatives of disc i at the start, (d3, d4, d5) of x and y and (d2, d3)
  // of omega, when they are known. start() sets them to zero, which is exact for a start under
  // constant forces (the paper's free fall from rest); otherwise the zeros leave a one-time
  // O(dt^2) velocity error, so the method shows order 2 instead of its own (see tests).
  void set_higher_derivatives(std::size_t i, double dt, const std::array<double, 3>& x_d,
                              const std::array<double, 3>& y_d, const std::array<double, 2>& w_d) {
    const double h3 = dt * dt * dt / 6, h4 = h3 * dt / 4, h5 = h4 * dt / 5;
    at(X3, i) = h3 * x_d[0], at(X4, i) = h4 * x_d[1], at(X5, i) = h5 * x_d[2];
    at(Y3, i) = h3 * y_d[0], at(Y4, i) = h4 * y_d[1], at(Y5, i) = h5 * y_d[2];
    if constexpr (Rotation) at(W2, i) = 0.5 * dt * dt * w_d[0], at(W3, i) = h3 * w_d[1];
  }

  // The scaled derivatives the method carries from step to step (a checkpoint must hold them
  // exactly: x1 = dt v is not recoverable bit for bit from v = x1 / dt), one named array each,
  // as views into the groups, valid until the next step.
  std::vector<NamedArray> state_views() const {
    std::vector<NamedArray> out;
    const double* first = reinterpret_cast<const double*>(groups_.data());
    for (std::size_t f = 0; f < kFields; ++f) {
      NamedArray a;
      a.name = kNames[f];
      a.interleaved = {first + f * kLanes, kFields * kLanes, discs_};
      out.push_back(std::move(a));
    }
    return out;
  }
  // The arrays state_views() names, in its order, each freed once copied into the groups.
  void set_state(std::vector<NamedArray> arrays) {  // moved from when the caller gives it up
    if (arrays.size() != kFields) throw std::invalid_argument("gear-pc state: wrong number of arrays");
    for (std::size_t f = 0; f < kFields; ++f) {
      NamedArray& a = arrays[f];
      if (a.name != kNames[f] || !a.is_contiguous() || a.size() != discs_)
        throw std::invalid_argument("gear-pc state: array " + a.name + " does not fit");
      const std::span<const double> values = a.data();
      for (std::size_t i = 0; i < discs_; ++i) at(static_cast<Field>(f), i) = values[i];
      std::vector<double>().swap(a.values);
    }
  }

  // Up to `steps` steps, calling after_step() after each force evaluation (true: stop). A step
  // is predict, forces at the predicted state, correct. The corrector of one step and the
  // predictor of the next run per disc inside the force evaluation's own pass over the discs
  // (ChuteForces::evaluate, which also wraps the predicted x), so a step reads the Gear
  // groups once. The run ends on a corrector: between runs the state is the corrected one
  // that outputs read.
 private:
  template <class Force, class AfterStep, class Mass, class Inertia>
  long run_with(Discs& d, Force& force, double dt, double length, long steps, AfterStep& after_step, Mass mass,
                Inertia inertia) {
    const std::size_t n = d.size();
    const double inv_dt = 1.0 / dt;
    const double h2 = 0.5 * dt * dt;
    const std::array<double, 6> c = translation_;
    const DiscPointers p(d);
    double *x = p.x, *y = p.y, *vx = p.vx, *vy = p.vy, *omega = p.omega;
    const double *fx = p.fx, *fy = p.fy, *torque = p.torque;
    std::int32_t* image = p.image;
    Group* const groups = groups_.data();
    auto correct = [=](DiscLane s) {
      double(&g)[kFields][kLanes] = groups[s.group].v;
      const std::size_t i = s.i, l = s.lane;
      const double inv_m = 1.0 / mass(i);
      correct5(c, h2 * fx[i] * inv_m - g[X2][l], x[i], g[X1][l], g[X2][l], g[X3][l], g[X4][l], g[X5][l]);
      correct5(c, h2 * fy[i] * inv_m - g[Y2][l], y[i], g[Y1][l], g[Y2][l], g[Y3][l], g[Y4][l], g[Y5][l]);
      if constexpr (Rotation) {
        // Gear's 4-value corrector for the first-order equation w' = tau / I: 3/8, 1, 3/4, 1/6.
        const double delta = dt * torque[i] / inertia(i) - g[W1][l];
        omega[i] += (3.0 / 8.0) * delta;
        g[W1][l] += delta;
        g[W2][l] += 0.75 * delta;
        g[W3][l] += (1.0 / 6.0) * delta;
      }
    };
    auto predict = [=](DiscLane s) {
      double(&g)[kFields][kLanes] = groups[s.group].v;
      const std::size_t i = s.i, l = s.lane;
      predict5(x[i], g[X1][l], g[X2][l], g[X3][l], g[X4][l], g[X5][l]);
      predict5(y[i], g[Y1][l], g[Y2][l], g[Y3][l], g[Y4][l], g[Y5][l]);
      if constexpr (Rotation) predict3(omega[i], g[W1][l], g[W2][l], g[W3][l]);
    };
    auto velocity = [=](DiscLane s) {
      vx[s.i] = groups[s.group].v[X1][s.lane] * inv_dt, vy[s.i] = groups[s.group].v[Y1][s.lane] * inv_dt;
    };
    // What correct and predict touch besides the discs' arrays, for the force pass to prefetch.
    const PreparedStream streams[] = {{groups, kFields * sizeof(double)}};
    long done = 0;
    while (done < steps) {
      if (done == 0)
        evaluate_after(d, force, length, [=](DiscLane s) { predict(s), velocity(s); }, streams);
      else
        evaluate_after(d, force, length, [=](DiscLane s) { correct(s), predict(s), velocity(s); }, streams);
      ++done;
      if (after_step()) break;
    }
    if (done > 0) {
      for (std::size_t i = 0; i < n; ++i) {
        correct(lane_of(i)), velocity(lane_of(i));
        if (!wrap_once(x[i], image[i], length)) wrap_periodic(x[i], image[i], length);
      }
    }
    return done;
  }

  double& at(Field f, std::size_t i) { return groups_[i / kLanes].v[f][i % kLanes]; }

  // Taylor predictor: the Pascal-triangle update of the Nordsieck vector.
  static void predict5(double& r0, double& r1, double& r2, double& r3, double& r4, double r5) {
    r0 += r1 + r2 + r3 + r4 + r5;
    r1 += 2 * r2 + 3 * r3 + 4 * r4 + 5 * r5;
    r2 += 3 * r3 + 6 * r4 + 10 * r5;
    r3 += 4 * r4 + 10 * r5;
    r4 += 5 * r5;
  }
  static void predict3(double& r0, double& r1, double& r2, double r3) {
    r0 += r1 + r2 + r3;
    r1 += 2 * r2 + 3 * r3;
    r2 += 3 * r3;
  }
  static void correct5(const std::array<double, 6>& c, double delta, double& r0, double& r1,
                       double& r2, double& r3, double& r4, double& r5) {
    r0 += c[0] * delta;
    r1 += c[1] * delta;
    r2 += c[2] * delta;
    r3 += c[3] * delta;
    r4 += c[4] * delta;
    r5 += c[5] * delta;
  }

  std::array<double, 6> translation_;
  std::size_t discs_ = 0;
  std::vector<Group> groups_;
};

// Velocity Verlet's half kick of disc i: v += (dt/2) F / M and, with Spin, omega += (dt/2) T / I.
template <bool Spin, class Mass, class Inertia>
[[gnu::always_inline]] inline void half_kick(const DiscPointers& p, std::size_t i, double half, Mass mass,
                                             Inertia inertia) {
  const double k = half / mass(i);
  p.vx[i] += k * p.fx[i];
  p.vy[i] += k * p.fy[i];
  if constexpr (Spin) p.omega[i] += half * p.torque[i] / inertia(i);
}

// Velocity Verlet's two halves as loops of their own: half kick and drift (with the periodic
// wrap), then half kick.
template <bool Spin>
void verlet_kick_drift(Discs& d, double dt, double length) {
  const double half = 0.5 * dt;
  const DiscPointers p(d);
  for (std::size_t i = 0; i < d.size(); ++i) {
    half_kick<Spin>(p, i, half, PerDisc{p.mass}, PerDisc{p.inertia});
    d.x[i] += dt * d.vx[i];
    d.y[i] += dt * d.vy[i];
    wrap_periodic(d.x[i], d.image[i], length);
  }
}

template <bool Spin>
void verlet_kick(Discs& d, double dt) {
  const DiscPointers p(d);
  for (std::size_t i = 0; i < d.size(); ++i) half_kick<Spin>(p, i, 0.5 * dt, PerDisc{p.mass}, PerDisc{p.inertia});
}

// Velocity Verlet as DEM codes run it (LAMMPS fix nve/sphere): half kick, drift, forces at the
// new positions with the half-step velocities, half kick. Second order for position-dependent
// forces; with velocity-dependent damping the force sees v(t + dt/2) in place of v(t + dt),
// which makes the velocity first order (measured in tests/physics/test_integrators.cpp).
template <bool Rotation>
class VelocityVerlet : public RunWithMaterials<VelocityVerlet<Rotation>> {
  friend RunWithMaterials<VelocityVerlet>;

 public:
  static const char* name() { return "velocity-verlet"; }
  // Nothing beyond the discs: the forces of the last evaluation (made with the half-step
  // velocities, so not recomputable from the state) stay in Discs::fx, fy, torque.
  std::vector<NamedArray> state_views() const { return {}; }
  void set_state(std::vector<NamedArray>) {}

  template <class Force>
  void start(Discs& d, Force& force, double) {
    force(d);
  }

  // Up to `steps` steps, calling after_step() after each force evaluation (true: stop). The
  // same arithmetic as step(), in fewer passes over memory: a step's closing half kick, the
  // next step's half kick and drift, and the force evaluation's own pass over the discs are
  // one loop (ChuteForces::evaluate), so each step reads the discs twice (that loop and the
  // pair loop) instead of four times. The run ends on a closing half kick: between runs the
  // velocities are the synchronous v(t) that outputs and observers read.
 private:
  template <class Force, class AfterStep, class Mass, class Inertia>
  long run_with(Discs& d, Force& force, double dt, double length, long steps, AfterStep& after_step, Mass mass,
                Inertia inertia) {
    const double half = 0.5 * dt;
    const DiscPointers p(d);
    double *x = p.x, *y = p.y;
    const double *vx = p.vx, *vy = p.vy;
    auto kick = [=](std::size_t i) { half_kick<Rotation>(p, i, half, mass, inertia); };
    auto drift = [=](std::size_t i) {  // evaluate_after wraps x
      x[i] += dt * vx[i];
      y[i] += dt * vy[i];
    };
    VelocityArrays predicted;
    if constexpr (requires { force.predicted_velocity_arrays(d.size()); }) predicted = force.predicted_velocity_arrays(d.size());
    // Predicting (integration.contact_onset resolved): after the drift the forces of the step
    // before are still in fx, fy, torque, so one more half kick's worth gives the velocity at the
    // new force's time without touching the state.
    auto steps_with = [&](auto predicting) {
      auto predict = [=](std::size_t i) {
        if constexpr (decltype(predicting)::value) {
          const double k = half / mass(i);
          predicted.vx[i] = vx[i] + k * p.fx[i];
          predicted.vy[i] = vy[i] + k * p.fy[i];
          if constexpr (Rotation) predicted.omega[i] = p.omega[i] + half * p.torque[i] / inertia(i);
        }
      };
      long done = 0;
      while (done < steps) {
        if (done == 0)
          evaluate_after(d, force, length, [&](std::size_t i) { kick(i), drift(i), predict(i); });
        else
          evaluate_after(d, force, length, [&](std::size_t i) { kick(i), kick(i), drift(i), predict(i); });
        ++done;
        if (after_step()) break;
      }
      return done;
    };
    long done = 0;
    if (predicted.vx != nullptr) {
      if constexpr (requires { force.read_predicted_velocities(true); }) {
        force.read_predicted_velocities(true);
        done = steps_with(std::true_type{});
        force.read_predicted_velocities(false);
      }
    } else {
      done = steps_with(std::false_type{});
    }
    if (done > 0) verlet_kick<Rotation>(d, dt);
    return done;
  }
};

}  // namespace chute
