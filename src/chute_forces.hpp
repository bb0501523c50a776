#pragma once
// Forces on the flowing discs for one contact law: gravity (eqs. 1-2), disc-disc and disc-bed
// contacts (eqs. 3-7), and the flat wall. Instantiated once per law; no run-time branch on which
// terms exist.

#include <cmath>

#include "bed.hpp"
#include "cell_list.hpp"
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

// Rates summed over all contacts at the last evaluation.
struct ForceTally {
  double power_normal = 0;
  double power_tangential = 0;
  double max_overlap_ratio = 0;  // largest xi / min(r_i, r_j)
};

template <class Law>
class ChuteForces {
 public:
  ChuteForces(Law law, BedDiscs bed, ForceSetup setup)
      : law_(law), bed_(std::move(bed)), setup_(setup) {}

  const Law& law() const { return law_; }
  const ForceTally& tally() const { return tally_; }
  const ForceSetup& setup() const { return setup_; }

  void operator()(Discs& d) {
    const std::size_t n = d.size();
    for (std::size_t i = 0; i < n; ++i) {
      d.fx[i] = d.mass[i] * setup_.gravity_x;
      d.fy[i] = d.mass[i] * setup_.gravity_y;
      if constexpr (Law::uses_rotation) d.torque[i] = 0;
    }
    tally_ = {};
    for_each_contact(d, [&](std::size_t i, std::size_t j, const ContactKinematics& c) {
      const ContactResponse r = law_.respond(c);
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
    });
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
    const std::size_t n = d.size();
    cells_.build(d, bed_, setup_.length, setup_.cell_size);
    cells_.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
      std::size_t i = a, j = b;
      if (i >= n) std::swap(i, j);  // a bed disc is always j
      double xj, yj, rj, vxj = 0, vyj = 0, wj = 0, m_eff;
      if (j < n) {
        xj = d.x[j], yj = d.y[j], rj = d.radius[j];
        vxj = d.vx[j], vyj = d.vy[j];
        if constexpr (Law::uses_rotation) wj = d.omega[j];
        m_eff = effective_mass(d.mass[i], d.mass[j]);
      } else {
        const std::size_t k = j - n;
        xj = bed_.x[k], yj = bed_.y[k], rj = bed_.radius[k];
        m_eff = bed_effective_mass(d.mass[i]);
      }
      const double dx = minimum_image(d.x[i] - xj, setup_.length);
      const double dy = d.y[i] - yj;
      const double reach = d.radius[i] + rj;
      const double dist2 = dx * dx + dy * dy;
      if (dist2 >= reach * reach || dist2 == 0) return;
      const double dist = std::sqrt(dist2);
      const double overlap = reach - dist;
      note_overlap(overlap, std::min(d.radius[i], rj));
      ContactKinematics c{dx / dist, dy / dist, overlap, d.vx[i] - vxj, d.vy[i] - vyj,
                          Law::uses_rotation ? d.omega[i] : 0.0, wj,
                          contact_lever(d.radius[i], overlap), contact_lever(rj, overlap), m_eff};
      visit(i, j, c);
    });
    if (setup_.flat_wall) {
      for (std::size_t i = 0; i < n; ++i) {
        const double overlap = d.radius[i] - d.y[i];
        if (overlap <= 0) continue;
        note_overlap(overlap, d.radius[i]);
        ContactKinematics c{0.0, 1.0, overlap, d.vx[i], d.vy[i],
                            Law::uses_rotation ? d.omega[i] : 0.0, 0.0,
                            contact_lever(d.radius[i], overlap), 0.0, bed_effective_mass(d.mass[i])};
        visit(i, kWall, c);
      }
    }
  }

 private:
  double bed_effective_mass(double m_i) const {
    return setup_.bed_infinite_mass ? m_i : effective_mass(m_i, setup_.bed_mass);
  }
  void note_overlap(double overlap, double r) {
    const double ratio = overlap / r;
    if (ratio > tally_.max_overlap_ratio) tally_.max_overlap_ratio = ratio;
  }

  Law law_;
  BedDiscs bed_;
  ForceSetup setup_;
  CellList cells_;
  ForceTally tally_;
};

}  // namespace chute
