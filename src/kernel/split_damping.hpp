#pragma once
// The split-damping method (integration.integrator: verlet-exact-damping): the contact law's
// conservative part integrated by velocity Verlet, its dissipative parts solved exactly, pair by
// pair, over half steps on either side. The pair loop of kernel/chute_forces.hpp is not used:
// the contacts are visited once per step, their elastic forces applied and the contacts kept
// for the relaxations.

#include <cstdint>
#include <type_traits>
#include <vector>

#include "core/discs.hpp"
#include "kernel/chute_forces.hpp"
#include "kernel/integrators.hpp"

namespace chute {

// A touching pair as the conservative pass found it, kept for the relaxation substeps.
struct ContactRecord {
  std::uint32_t i;
  std::uint32_t j;  // flow disc, or kImmovable (a bed disc or the wall)
  double nx, ny, overlap, lever_i, lever_j, m_eff;
  // What the two relaxations that use this record share (SplitDampingForces::note_decays): the
  // inverse masses and moments of inertia, the spring's impulse and the decay factors over h.
  double inv_mi = 0, inv_mj = 0, inv_ii = 0, inv_ij = 0;
  double spring_impulse = 0;
  DampingDecay normal_decay{};
  double slip_decay = 1;
};
inline constexpr std::uint32_t kImmovable = static_cast<std::uint32_t>(-1);

// Energy removed directly by relaxation substeps since the last take_losses().
struct RelaxationLosses {
  double normal = 0, tangential = 0;
};

// A chute's forces as the split method needs them: the conservative part (gravity and the
// law's elastic force) and the exact relaxation of the dissipative part.
template <class Law>
class SplitDampingForces : public ChuteForces<Law> {
 public:
  using ChuteForces<Law>::ChuteForces;

  // Gravity and the elastic force of every contact, recording each contact for relax().
  void conservative(Discs& d) {
    const std::size_t n = d.size();
    contacts_.clear();
    const Law& law = this->law();
    this->pass_then_visit_contacts(d, [&](std::size_t i, std::size_t j, const ContactKinematics& c) {
      const double f = law.normal.elastic_force(c.overlap);
      d.fx[i] += f * c.nx;
      d.fy[i] += f * c.ny;
      if (j < n) d.fx[j] -= f * c.nx, d.fy[j] -= f * c.ny;
      contacts_.push_back({static_cast<std::uint32_t>(i), j < n ? static_cast<std::uint32_t>(j) : kImmovable, c.nx,
                           c.ny, c.overlap, c.lever_i, c.lever_j, c.m_eff});
    });
    decays_for_ = -1;
  }

  // Applies, contact by contact, the exact solution over a time h of the law's dissipative
  // parts alone (Shardlow-style splitting: damping_impulse_with and the law's slip_impulse_with). Each
  // update conserves the pair's momentum and angular momentum and never adds kinetic energy,
  // whatever gamma h is. Sweeps run forward or backward so that two half steps compose
  // symmetrically.
  void relax(Discs& d, double h, bool forward) {
    if (h != decays_for_) note_decays(d, h);
    const std::size_t count = contacts_.size();
    for (std::size_t k = 0; k < count; ++k) relax_one(d, contacts_[forward ? k : count - 1 - k]);
  }

  RelaxationLosses take_losses() {
    const RelaxationLosses out = losses_;
    losses_ = {};
    return out;
  }

 private:
  // The decay factors of every recorded contact over h. They depend on the pair's masses,
  // levers and overlap, not on its velocities, so the two relaxations of a record share them,
  // and pairs of one type (equal discs: every flow pair, every bed pair) share one exp(): a
  // contact whose inputs have the same bits as the previous one's takes its factors, which are
  // then the bits it would compute itself.
  void note_decays(const Discs& d, double h) {
    double last_rate = -1, last_inv_mu = -1, last_slip_m = -1, last_inv_k = -1;
    bool last_free = true;
    DampingDecay normal{};
    double slip = 1;
    for (ContactRecord& c : contacts_) {
      const bool free_j = c.j != kImmovable;
      const Law& law = free_j ? this->law() : this->bed_law();
      const double inv_mi = 1.0 / d.mass[c.i], inv_mj = free_j ? 1.0 / d.mass[c.j] : 0.0;
      const double inv_mu = inv_mi + inv_mj;
      c.inv_mi = inv_mi, c.inv_mj = inv_mj;
      c.spring_impulse = law.normal.elastic_force(c.overlap) * h;
      if constexpr (Law::uses_rotation) c.inv_ii = 1.0 / d.inertia[c.i], c.inv_ij = free_j ? 1.0 / d.inertia[c.j] : 0.0;
      if (law.normal.damps()) {
        const double rate = law.normal.damping_rate(c.m_eff, c.overlap);
        if (rate != last_rate || inv_mu != last_inv_mu) {
          normal = damping_decay(rate, inv_mu, h, law.normal.opening_share);
          last_rate = rate, last_inv_mu = inv_mu;
        }
        c.normal_decay = normal;
      }
      if constexpr (Law::uses_rotation) {
        if (!law.friction.active()) continue;
        const double read_inv_k = read_inverse_mass(c, law);
        if (c.m_eff != last_slip_m || read_inv_k != last_inv_k || free_j != last_free) {
          slip = law.friction.slip_decay(c.m_eff, read_inv_k, h);
          last_slip_m = c.m_eff, last_inv_k = read_inv_k, last_free = free_j;
        }
        c.slip_decay = slip;
      }
    }
    decays_for_ = h;
  }

  // What an impulse q along t does to the slip as the law reads eq. 6 (ContactLaw::respond): the
  // partner's rotation enters with the reading's sign.
  static double read_inverse_mass(const ContactRecord& c, const Law& law) {
    return c.inv_mi + c.inv_mj + c.lever_i * c.lever_i * c.inv_ii +
           law.reading.partner_spin_sign * (c.lever_j * c.lever_j * c.inv_ij);
  }

  void relax_one(Discs& d, const ContactRecord& c) {
    const std::size_t i = c.i, j = c.j;
    const bool free_j = j != kImmovable;
    const Law& law = free_j ? this->law() : this->bed_law();
    const double inv_mi = c.inv_mi, inv_mj = c.inv_mj;
    const double vxj = free_j ? d.vx[j] : 0.0, vyj = free_j ? d.vy[j] : 0.0;
    // Normal: impulse p on i along n (and -p on j).
    const double u0 = (d.vx[i] - vxj) * c.nx + (d.vy[i] - vyj) * c.ny;
    const double inv_mu = inv_mi + inv_mj;
    const double spring_impulse = c.spring_impulse;
    double p = 0;
    if (law.normal.damps()) {
      p = damping_impulse_with(c.normal_decay, u0, inv_mu, spring_impulse, law.normal.clamp);
      apply_impulse(d, i, j, free_j, p * c.nx, p * c.ny, inv_mi, inv_mj);
      losses_.normal -= p * (u0 + (u0 + p * inv_mu)) * 0.5;  // kinetic energy removed, >= 0
    }
    if constexpr (Law::uses_rotation) {
      if (!law.friction.active()) return;
      const double tx = -c.ny, ty = c.nx;
      const double inv_ii = c.inv_ii, inv_ij = c.inv_ij;
      const double wj = free_j ? d.omega[j] : 0.0;
      const double vxj2 = free_j ? d.vx[j] : 0.0, vyj2 = free_j ? d.vy[j] : 0.0;
      // The contact point's slip w0 and what an impulse q along t does to it (w0 + q inv_k), and
      // the slip as the law reads eq. 6 (ContactLaw::respond), which the relaxation decays: the
      // partner's rotation enters it with the reading's sign, in the slip and in its response.
      const double spin_sign = law.reading.partner_spin_sign;
      const double along_t = (d.vx[i] - vxj2) * tx + (d.vy[i] - vyj2) * ty;
      const double w0 = along_t - (c.lever_i * d.omega[i] + c.lever_j * wj);
      const double inv_k = inv_mi + inv_mj + c.lever_i * c.lever_i * inv_ii + c.lever_j * c.lever_j * inv_ij;
      const double read_w0 = along_t - (c.lever_i * d.omega[i] + spin_sign * (c.lever_j * wj));
      const double read_inv_k = read_inverse_mass(c, law);
      const double cap_impulse = law.reading.cap_on_elastic > 0 ? spring_impulse : spring_impulse + p;
      const double q = law.friction.slip_impulse_with(c.slip_decay, read_w0, read_inv_k, cap_impulse);
      apply_impulse(d, i, j, free_j, q * tx, q * ty, inv_mi, inv_mj);
      d.omega[i] -= c.lever_i * q * inv_ii;
      if (free_j) d.omega[j] -= c.lever_j * q * inv_ij;
      losses_.tangential -= q * (w0 + (w0 + q * inv_k)) * 0.5;  // kinetic energy removed (as printed: may be < 0)
    }
  }

  static void apply_impulse(Discs& d, std::size_t i, std::size_t j, bool free_j, double jx, double jy,
                            double inv_mi, double inv_mj) {
    d.vx[i] += jx * inv_mi;
    d.vy[i] += jy * inv_mi;
    if (free_j) d.vx[j] -= jx * inv_mj, d.vy[j] -= jy * inv_mj;
  }

  std::vector<ContactRecord> contacts_;
  double decays_for_ = -1;  // the h of the records' decay factors (-1: not yet computed)
  RelaxationLosses losses_;
};

// The forces an integrator steps with: the split method relaxes its contacts itself.
template <bool Rotation>
class VerletExactDamping;
template <class Law, class Integrator>
using ForcesFor =
    std::conditional_t<requires { Integrator::relaxes_contacts; }, SplitDampingForces<Law>, ChuteForces<Law>>;

// Strang splitting of the paper's law: velocity Verlet for the conservative forces (Hertz
// spring, gravity), and the linear dissipative parts (normal damping, viscous friction with its
// Coulomb cap) as exact pairwise relaxations over half steps before and after it:
//   relax(dt/2, forward) . Verlet(dt) . relax(dt/2, backward).
// The damping rates gamma_N dt ~ 1 that make explicit methods blow up
// (docs/model.md#time-step-and-stability) only set how far each pair relaxes; the step is
// limited by the Hertz spring's frequency instead. The Force must provide conservative(Discs&)
// and relax(Discs&, h, forward): SplitDampingForces for a chute.
template <bool Rotation>
class VerletExactDamping {
 public:
  static const char* name() { return "verlet-exact-damping"; }
  static constexpr bool relaxes_contacts = true;
  // Nothing beyond the discs: the conservative forces and the contact list depend on the
  // positions only, so start() recomputes them bit for bit (and Discs::fx, fy keep them too).
  std::vector<NamedArray> state_views() const { return {}; }
  void set_state(std::vector<NamedArray>) {}

  template <class Force>
  void start(Discs& d, Force& force, double) {
    force.conservative(d);
  }

  template <class Force>
  void step(Discs& d, Force& force, double dt, double length) {
    force.relax(d, 0.5 * dt, true);
    verlet_kick_drift<false>(d, dt, length);  // conservative forces exert no torque
    force.conservative(d);
    verlet_kick<false>(d, dt);
    force.relax(d, 0.5 * dt, false);
  }

  // Up to `steps` steps, calling after_step() after each (true: stop).
  template <class Force, class AfterStep>
  long run(Discs& d, Force& force, double dt, double length, long steps, AfterStep&& after_step) {
    long done = 0;
    while (done < steps) {
      step(d, force, dt, length);
      ++done;
      if (after_step()) break;
    }
    return done;
  }
};

}  // namespace chute
