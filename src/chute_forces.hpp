#pragma once
// Forces on the flowing discs for one contact law: gravity (eqs. 1-2), disc-disc and disc-bed
// contacts (eqs. 3-7), and the flat wall. Instantiated once per law; no run-time branch on which
// terms exist.

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "bed.hpp"
#include "cell_list.hpp"
#include "neighbour_list.hpp"
#include "contact_law.hpp"
#include "discs.hpp"

namespace chute {

struct ForceSetup {
  double gravity_x = 0, gravity_y = 0;  // acceleration components, m/s^2
  double length = 0;                    // periodic length L
  double cell_size = 0;                 // >= largest r_i + r_j
  double bed_mass = 0;                  // mass a bed disc/wall counts with in eq. 7
  bool bed_infinite_mass = false;       // M_eff = M_i for bed contacts
  bool flat_wall = false;               // frictional wall on y = 0
};

// A touching pair as the conservative pass found it, kept for the relaxation substeps.
struct ContactRecord {
  std::uint32_t i;
  std::uint32_t j;  // flow disc if < n; otherwise immovable (bed disc or wall)
  double nx, ny, overlap, lever_i, lever_j, m_eff;
};

// Energy removed directly by relaxation substeps since the last take_losses().
struct RelaxationLosses {
  double normal = 0, tangential = 0;
};

// Rates summed over all contacts at the last evaluation.
struct ForceTally {
  double power_normal = 0;
  double power_tangential = 0;
  double max_overlap_ratio = 0;  // largest xi / min(r_i, r_j)
  std::size_t overlap_i = 0, overlap_j = 0;
  // Guard quantities, sampled in the loop that already visits every disc.
  double max_speed_per_radius_sq = 0;  // largest (|v| / r)^2, 1/s^2
  std::size_t fastest = 0;
  double lowest_height = std::numeric_limits<double>::infinity();
  std::size_t lowest = 0;
  bool finite = true;
};

template <class Law>
class ChuteForces {
 public:
  // The neighbour list keeps pairs within reach + skin; a tenth of the largest reach trades
  // few extra candidate pairs in a dense packing against rebuilds every few hundred steps.
  static constexpr double kSkinFraction = 0.1;

  ChuteForces(Law law, BedDiscs bed, ForceSetup setup)
      : law_(law), bed_(std::move(bed)), setup_(setup), list_(setup.cell_size, kSkinFraction * setup.cell_size) {}

  long neighbour_builds() const { return list_.builds(); }
  const std::vector<double>& neighbour_origin_x() const { return list_.origin_x(); }
  const std::vector<double>& neighbour_origin_y() const { return list_.origin_y(); }
  void restore_neighbours(const Discs& d, const std::vector<double>& x0, const std::vector<double>& y0) {
    list_.rebuild_at(d, x0, y0, bed_, setup_.length);
  }

  const Law& law() const { return law_; }
  const ForceTally& tally() const { return tally_; }
  const ForceSetup& setup() const { return setup_; }
  std::size_t occupied_cells() const { return list_.occupied_cells(); }  // at the last neighbour-list build

  // Threads for the pair forces (1: none). Any count gives the same bits: see threaded_pairs().
  void set_threads(int threads) { threads_ = threads < 1 ? 1 : threads; }
  int threads() const { return threads_; }

  void operator()(Discs& d) {
    const std::size_t n = d.size();
    tally_ = {};
    for (std::size_t i = 0; i < n; ++i) {
      d.fx[i] = d.mass[i] * setup_.gravity_x;
      d.fy[i] = d.mass[i] * setup_.gravity_y;
      if constexpr (Law::uses_rotation) d.torque[i] = 0;
      sample_guards(d, i);
    }
    tally_.finite = std::isfinite(finite_sum_);
    auto apply = [&](std::size_t i, std::size_t j, const ContactResponse& r) {
      d.fx[i] += r.fx;
      d.fy[i] += r.fy;
      if constexpr (Law::uses_rotation) d.torque[i] += r.torque_i;
      if (j < n) {
        d.fx[j] -= r.fx;
        d.fy[j] -= r.fy;
        if constexpr (Law::uses_rotation) d.torque[j] += r.torque_j;
      }
      tally_.power_normal += r.power_normal;
      tally_.power_tangential += r.power_tangential;
    };
    if (threads_ > 1) {
      threaded_pairs(d, apply);
      for_each_wall_contact(d, [&](std::size_t i, std::size_t j, const ContactKinematics& c) { apply(i, j, law_.respond(c)); });
      return;
    }
    for_each_contact(d, [&](std::size_t i, std::size_t j, const ContactKinematics& c) { apply(i, j, law_.respond(c)); });
  }

  // Conservative part only (gravity and the Hertz spring of eq. 4), recording every contact
  // for relax(); used by the split integrator, which treats the dissipative parts exactly.
  void conservative(Discs& d) {
    const std::size_t n = d.size();
    tally_ = {};
    for (std::size_t i = 0; i < n; ++i) {
      d.fx[i] = d.mass[i] * setup_.gravity_x;
      d.fy[i] = d.mass[i] * setup_.gravity_y;
      sample_guards(d, i);
    }
    tally_.finite = std::isfinite(finite_sum_);
    contacts_.clear();
    for_each_contact(d, [&](std::size_t i, std::size_t j, const ContactKinematics& c) {
      const double f = hertz_elastic_force(law_.normal.k_N, c.overlap);
      d.fx[i] += f * c.nx;
      d.fy[i] += f * c.ny;
      if (j < n) d.fx[j] -= f * c.nx, d.fy[j] -= f * c.ny;
      contacts_.push_back({static_cast<std::uint32_t>(i), j < n ? static_cast<std::uint32_t>(j) : kImmovable,
                           c.nx, c.ny, c.overlap, c.lever_i, c.lever_j, c.m_eff});
    });
  }

  // Applies, contact by contact, the exact solution over a time h of the linear dissipative
  // parts of eqs. 4-5 alone (Shardlow-style splitting). For one pair, the normal relative
  // velocity u obeys u' = -lambda u with lambda = gamma_N M_eff / mu (mu the pair's reduced
  // mass; 1 for two free discs with eq. 7's M_eff), so u(h) = u exp(-lambda h); the slip w
  // decays likewise at gamma_S M_eff K (K the inverse mass of the slip coordinate, rotation
  // included) until the Coulomb cap mu |F_N| h limits the impulse. Each update conserves the
  // pair's momentum and angular momentum and never adds kinetic energy, whatever gamma h is.
  // Sweeps run forward or backward so that two half steps compose symmetrically.
  void relax(Discs& d, double h, bool forward) {
    const std::size_t count = contacts_.size();
    for (std::size_t k = 0; k < count; ++k) relax_one(d, contacts_[forward ? k : count - 1 - k], h);
  }

  RelaxationLosses take_losses() {
    const RelaxationLosses out = losses_;
    losses_ = {};
    return out;
  }

  // Elastic energy stored in all contacts at the current positions (MODEL.md bookkeeping).
  double elastic_energy(const Discs& d) {
    double sum = 0;
    for_each_contact(d, [&](std::size_t, std::size_t, const ContactKinematics& c) {
      sum += hertz_elastic_energy(law_.normal.k_N, c.overlap);
    });
    return sum;
  }

  // Visits every touching pair (i flow, j flow or n + bed index, or kWall) with its kinematics.
  static constexpr std::size_t kWall = static_cast<std::size_t>(-1);
  template <class Visit>
  void for_each_contact(const Discs& d, Visit&& visit) {
    refresh_list(d);
    for (std::size_t q = 0; q < list_.pairs().size(); ++q) {
      FoundContact f;
      if (!pair_contact(d, q, f)) continue;
      note_overlap(f.c.overlap, f.min_radius, f.i, f.j);
      visit(f.i, f.j, f.c);
    }
    for_each_wall_contact(d, visit);
  }

  template <class Visit>
  void for_each_wall_contact(const Discs& d, Visit&& visit) {
    if (!setup_.flat_wall) return;
    for (std::size_t i = 0; i < d.size(); ++i) {
      const double overlap = d.radius[i] - d.y[i];
      if (overlap <= 0) continue;
      note_overlap(overlap, d.radius[i], i, kWall);
      ContactKinematics c{0.0, 1.0, overlap, d.vx[i], d.vy[i],
                          Law::uses_rotation ? d.omega[i] : 0.0, 0.0,
                          contact_lever(d.radius[i], overlap), 0.0, bed_effective_mass(d.mass[i])};
      visit(i, kWall, c);
    }
  }

 private:
  struct FoundContact {
    std::size_t i = 0, j = 0;
    ContactKinematics c{};
    double min_radius = 0;
  };

  // Candidate pair (i flow, j flow or bed) of the list: true and its kinematics if they touch.
  [[gnu::always_inline]] bool pair_contact(const Discs& d, std::size_t pair, FoundContact& out) const {
    const std::size_t n = d.size();
    const std::size_t i = list_.pairs()[pair].i, j = list_.pairs()[pair].j;
    double xj, yj, rj, vxj = 0, vyj = 0, wj = 0;
    if (j < n) {
      xj = d.x[j], yj = d.y[j], rj = d.radius[j];
    } else {
      const std::size_t k = j - n;
      xj = bed_.x[k], yj = bed_.y[k], rj = bed_.radius[k];
    }
    double dx = d.x[i] - xj;  // both within a step of [0, L]: one image shift at most
    const double half = 0.5 * setup_.length;
    dx = dx > half ? dx - setup_.length : (dx < -half ? dx + setup_.length : dx);
    const double dy = d.y[i] - yj;
    const double reach = d.radius[i] + rj;
    const double dist2 = dx * dx + dy * dy;
    if (dist2 >= reach * reach || dist2 == 0) return false;
    // Touching: only now the velocities and the eq. 7 mass (most candidates do not touch).
    double m_eff;
    if (j < n) {
      vxj = d.vx[j], vyj = d.vy[j];
      if constexpr (Law::uses_rotation) wj = d.omega[j];
      m_eff = effective_mass(d.mass[i], d.mass[j]);
    } else {
      m_eff = bed_effective_mass(d.mass[i]);
    }
    const double dist = std::sqrt(dist2);
    const double inv_dist = 1.0 / dist;
    const double overlap = reach - dist;
    out.i = i;
    out.j = j;
    out.min_radius = std::min(d.radius[i], rj);
    out.c = {dx * inv_dist, dy * inv_dist, overlap, d.vx[i] - vxj, d.vy[i] - vyj,
             Law::uses_rotation ? d.omega[i] : 0.0, wj,
             contact_lever(d.radius[i], overlap), contact_lever(rj, overlap), m_eff};
    return true;
  }

  // Responses of the disc-disc and disc-bed contacts computed in parallel over contiguous ranges
  // of the neighbour list, then applied in one serial pass in list order: the same contacts,
  // summed into each disc in the same order as the serial loop, so every thread count gives
  // identical bits.
  struct PairRecord {
    std::uint32_t i, j;
    double overlap, min_radius;
    ContactResponse r;
  };
  template <class Apply>
  void threaded_pairs(const Discs& d, Apply& apply) {
    refresh_list(d);
    const std::size_t count = list_.pairs().size();
    const std::size_t chunks = std::max<std::size_t>(1, std::min<std::size_t>(count, 4 * static_cast<std::size_t>(threads_)));
    if (records_.size() < chunks) records_.resize(chunks);
#pragma omp parallel for schedule(static, 1) num_threads(threads_)
    for (long k = 0; k < static_cast<long>(chunks); ++k) {
      std::vector<PairRecord>& out = records_[static_cast<std::size_t>(k)];
      out.clear();
      const std::size_t first = count * static_cast<std::size_t>(k) / chunks;
      const std::size_t last = count * static_cast<std::size_t>(k + 1) / chunks;
      for (std::size_t q = first; q < last; ++q) {
        FoundContact f;
        if (!pair_contact(d, q, f)) continue;
        out.push_back({static_cast<std::uint32_t>(f.i), static_cast<std::uint32_t>(f.j), f.c.overlap, f.min_radius,
                       law_.respond(f.c)});
      }
    }
    for (std::size_t k = 0; k < chunks; ++k)
      for (const PairRecord& p : records_[k]) {
        note_overlap(p.overlap, p.min_radius, p.i, p.j);
        apply(p.i, p.j, p.r);
      }
  }

  void refresh_list(const Discs& d) { list_.update(d, bed_, setup_.length); }

  double bed_effective_mass(double m_i) const {
    return setup_.bed_infinite_mass ? m_i : effective_mass(m_i, setup_.bed_mass);
  }
  static constexpr std::uint32_t kImmovable = static_cast<std::uint32_t>(-1);

  void relax_one(Discs& d, const ContactRecord& c, double h) {
    const std::size_t i = c.i, j = c.j;
    const bool free_j = j != kImmovable;
    const double inv_mi = 1.0 / d.mass[i], inv_mj = free_j ? 1.0 / d.mass[j] : 0.0;
    const double vxj = free_j ? d.vx[j] : 0.0, vyj = free_j ? d.vy[j] : 0.0;
    // Normal: impulse p on i along n (and -p on j).
    const double u0 = (d.vx[i] - vxj) * c.nx + (d.vy[i] - vyj) * c.ny;
    const double inv_mu = inv_mi + inv_mj;
    const double spring_impulse = hertz_elastic_force(law_.normal.k_N, c.overlap) * h;
    double p = 0;
    if (law_.normal.damps()) {
      const double u1 = u0 * std::exp(-law_.normal.gamma_N * c.m_eff * inv_mu * h);
      p = (u1 - u0) / inv_mu;
      if (law_.normal.clamps()) p = std::max(p, -spring_impulse);  // total normal force >= 0 over the substep
      apply_impulse(d, i, j, free_j, p * c.nx, p * c.ny, inv_mi, inv_mj);
      losses_.normal -= p * (u0 + (u0 + p * inv_mu)) * 0.5;  // kinetic energy removed, >= 0
    }
    if constexpr (Law::uses_rotation) {
      if (!law_.friction.active()) return;
      const double tx = -c.ny, ty = c.nx;
      const double inv_ii = 1.0 / d.inertia[i], inv_ij = free_j ? 1.0 / d.inertia[j] : 0.0;
      const double wj = free_j ? d.omega[j] : 0.0;
      const double vxj2 = free_j ? d.vx[j] : 0.0, vyj2 = free_j ? d.vy[j] : 0.0;
      const double w0 = (d.vx[i] - vxj2) * tx + (d.vy[i] - vyj2) * ty - (c.lever_i * d.omega[i] + c.lever_j * wj);
      const double inv_k = inv_mi + inv_mj + c.lever_i * c.lever_i * inv_ii + c.lever_j * c.lever_j * inv_ij;
      const double w1 = w0 * std::exp(-law_.friction.gamma_S * c.m_eff * inv_k * h);
      double q = (w1 - w0) / inv_k;
      const double cap = law_.friction.mu * std::abs(spring_impulse + p);  // mu |F_N| h
      q = std::clamp(q, -cap, cap);
      apply_impulse(d, i, j, free_j, q * tx, q * ty, inv_mi, inv_mj);
      d.omega[i] -= c.lever_i * q * inv_ii;
      if (free_j) d.omega[j] -= c.lever_j * q * inv_ij;
      losses_.tangential -= q * (w0 + (w0 + q * inv_k)) * 0.5;
    }
  }

  static void apply_impulse(Discs& d, std::size_t i, std::size_t j, bool free_j, double jx, double jy,
                            double inv_mi, double inv_mj) {
    d.vx[i] += jx * inv_mi;
    d.vy[i] += jy * inv_mi;
    if (free_j) d.vx[j] -= jx * inv_mj, d.vy[j] -= jy * inv_mj;
  }

  void note_overlap(double overlap, double r, std::size_t i, std::size_t j) {
    if (!(overlap > tally_.max_overlap_ratio * r)) return;  // divides only for a new maximum
    tally_.max_overlap_ratio = overlap / r, tally_.overlap_i = i, tally_.overlap_j = j;
  }
  void sample_guards(const Discs& d, std::size_t i) {
    if (i == 0) {
      finite_sum_ = 0;
      if (inv_radius_sq_.size() != d.size()) {
        inv_radius_sq_.resize(d.size());
        for (std::size_t k = 0; k < d.size(); ++k) inv_radius_sq_[k] = 1.0 / (d.radius[k] * d.radius[k]);
      }
    }
    finite_sum_ += d.x[i] + d.y[i] + d.vx[i] + d.vy[i];
    const double speed2 = (d.vx[i] * d.vx[i] + d.vy[i] * d.vy[i]) * inv_radius_sq_[i];
    if (speed2 > tally_.max_speed_per_radius_sq) tally_.max_speed_per_radius_sq = speed2, tally_.fastest = i;
    if (d.y[i] < tally_.lowest_height) tally_.lowest_height = d.y[i], tally_.lowest = i;
  }

  Law law_;
  BedDiscs bed_;
  ForceSetup setup_;
  NeighbourList list_;
  ForceTally tally_;
  std::vector<ContactRecord> contacts_;
  std::vector<std::vector<PairRecord>> records_;
  std::vector<double> inv_radius_sq_;  // per flow disc, for the step-length guard
  int threads_ = 1;
  RelaxationLosses losses_;
  double finite_sum_ = 0;
};

}  // namespace chute
