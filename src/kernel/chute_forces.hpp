#pragma once
// Forces on the flowing discs for one contact law: gravity (eqs. 1-2), disc-disc and disc-bed
// contacts (eqs. 3-7), and the flat wall. Instantiated once per law; no run-time branch on which
// terms exist.

#include <algorithm>
#include <array>
#include <bit>
#include <omp.h>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "kernel/cell_list.hpp"
#include "kernel/neighbour_list.hpp"
#include "core/contact_law.hpp"
#include "core/contacts.hpp"
#include "core/discs.hpp"

namespace chute {

struct ForceSetup {
  double gravity_x = 0, gravity_y = 0;  // acceleration components, m/s^2
  double length = 0;                    // periodic length L
  double cell_size = 0;                 // >= largest r_i + r_j
  double bed_mass = 0;                  // mass a bed disc/wall counts with in eq. 7
  bool bed_infinite_mass = false;       // M_eff = M_i for bed contacts
  bool flat_wall = false;               // frictional wall on y = 0
  bool bed_friction = true;             // false: bed and wall contacts carry no tangential force
  double lever_overlap_share = 0.5;     // the levers r - share xi (lever_arm): 0.5 contact point, 0 radius
  // integration.contact_onset resolved: h of onset_damping_share (dt/2; 0: sampled), and whether
  // the integrator hands the pair loop velocities predicted to the force's time (velocity Verlet).
  double onset_half_window = 0;
  bool predicted_velocities = false;
};

// The law of the bed's contacts: the flow's, or with a frictionless bed the flow's normal part
// alone (a viscous friction with gamma_S = mu = 0 gives a zero force and no loss). A law with
// a tangential spring has no frictionless form here: its spring would still release energy.
template <class Law>
Law bed_law_of(const Law& law, bool bed_friction) {
  Law bed = law;
  if (bed_friction) return bed;
  if constexpr (Law::has_history || Law::has_rolling) {
    throw std::logic_error("a frictionless bed is defined for the viscous tangential law without rolling resistance");
  } else if constexpr (Law::uses_rotation) {
    bed.friction.gamma_S = 0;
    bed.friction.mu = 0;
  }
  return bed;
}

// Rates summed over all contacts at the last evaluation.
struct ForceTally {
  double power_normal = 0;
  double power_tangential = 0;
  double max_overlap_ratio = 0;  // largest xi / min(r_i, r_j)
  std::size_t overlap_i = 0, overlap_j = 0;
  // Guard quantities, sampled in the loop that already visits every disc.
  double max_speed_per_radius_sq = 0;  // largest (|v| / r)^2, 1/s^2
  // Negative if a centre is below y = 0. The value and the discs (fastest, lowest) are set by
  // ChuteForces::locate_extremes, called only when a guard trips.
  double lowest_height = 0;
  std::size_t fastest = 0;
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
      : law_(law), bed_law_(bed_law_of(law, setup.bed_friction)), bed_(std::move(bed)), setup_(setup),
        list_(setup.cell_size, kSkinFraction * setup.cell_size, 1.0, kMaxLag) {}

  // Pairs whose indices lie further apart go to the list's far pairs, computed after the pass
  // over the discs; the pair loop trails that pass by at most this many discs (a window of
  // about 1.5 MB that stays in cache), see evaluate().
  static constexpr std::uint32_t kMaxLag = 8192;
  // Discs per chunk of the pass over the discs, after each of which the pair blocks it made
  // ready are computed, and the lag beyond which pairs are far (tests; rebuilds the list at the
  // next evaluation). Any chunk gives the same bits (tests/physics/test_kernel_oracle.cpp).
  void set_chunking(std::size_t chunk, std::uint32_t max_lag) {
    chunk_ = chunk < 1 ? 1 : chunk;
    list_ = NeighbourList(setup_.cell_size, kSkinFraction * setup_.cell_size, 1.0, max_lag);
    list_.set_threads(threads_, threaded_from_);
    if constexpr (Law::has_history) near_stretch_.clear(), far_stretch_.clear(), bed_stretch_.clear();
  }
  std::size_t far_pairs() const { return list_.far_pairs().size(); }  // at the last build

  long neighbour_builds() const { return list_.builds(); }
  // True when the pair loop, the per-disc pass and the integrators take radius, mass and moment
  // of inertia as constants (note_materials), as of the last neighbour-list build;
  // set_uniform_kernel(false) forbids it (tests compare the two).
  bool uniform_discs() const { return uniform_; }
  double uniform_mass() const { return uniform_mass_; }
  double uniform_inertia() const { return uniform_inertia_; }
  void set_uniform_kernel(bool allowed) {
    uniform_allowed_ = allowed;
    uniform_ = uniform_ && allowed;
  }
  const std::vector<double>& neighbour_origin_x() const { return list_.origin_x(); }
  const std::vector<double>& neighbour_origin_y() const { return list_.origin_y(); }
  void restore_neighbours(const Discs& d, const std::vector<double>& x0, const std::vector<double>& y0) {
    const ContactHistory kept = kept_history(d.size());
    list_.rebuild_at(d, x0, y0, bed_, setup_.length);
    note_materials(d);
    carry_history(kept, d.size());
  }

  // ----- the tangential springs' stretches (laws with history) -----------------------------
  // One stretch per candidate pair of each list (near, far, bed) and one per disc for the flat
  // wall, zero for a pair apart: a spring exists only while its contact is closed. A rebuild of
  // the list carries each stretch to its pair's new place (carry_history), keyed by the pair's
  // discs, which do not change when a disc crosses the periodic seam.
  // As (i, partner, stretch) triples of the touching contacts: partner j < n a flow disc,
  // n + k bed disc k, -1 the wall. For checkpoints (Engine::contact_history).
  std::vector<double> contact_history(std::size_t n) const {
    std::vector<double> out;
    if constexpr (Law::has_history) {
      const ContactHistory h = kept_history(n);
      out.reserve(3 * h.entries.size());
      for (const auto& [key, stretch] : h.entries) {
        const auto [i, partner] = split_key(key);
        out.insert(out.end(), {static_cast<double>(i), partner, stretch});
      }
    }
    return out;
  }
  // Sets the stretches from such triples, on the list as it stands (after restore_neighbours).
  void set_contact_history(const std::vector<double>& triples, std::size_t n) {
    if constexpr (Law::has_history) {
      ContactHistory h;
      for (std::size_t k = 0; k + 2 < triples.size(); k += 3) {
        const double partner = triples[k + 1];
        const auto i = static_cast<std::size_t>(triples[k]);
        const std::uint64_t key = partner < 0 ? wall_key(i) : pair_key(i, static_cast<std::size_t>(partner));
        h.entries.push_back({key, triples[k + 2]});
      }
      std::sort(h.entries.begin(), h.entries.end());
      carry_history(h, n);
    } else {
      (void)triples, (void)n;
    }
  }
  // The energy the tangential springs hold, sum of k_T s^2 / 2.
  double spring_energy() const {
    double sum = 0;
    if constexpr (Law::has_history)
      for (const auto* v : {&near_stretch_, &far_stretch_, &bed_stretch_, &wall_stretch_})
        for (double s : *v) sum += law_.friction.spring_energy(s);
    return sum;
  }
  // Whether force evaluations advance the springs and the rolling cap (false: an integrator's
  // start, which evaluates the forces at a state without stepping to it).
  void set_stepping(double dt) {
    if constexpr (Law::has_history) law_.friction.dt = dt, law_.friction.inv_dt = dt > 0 ? 1.0 / dt : 0.0;
    if constexpr (Law::has_rolling) law_.rolling.inv_dt = dt > 0 ? 1.0 / dt : 0.0;
    bed_law_ = bed_law_of(law_, setup_.bed_friction);
  }

  const Law& law() const { return law_; }
  const Law& bed_law() const { return bed_law_; }  // of bed discs and the wall
  const ForceTally& tally() const { return tally_; }
  const ForceSetup& setup() const { return setup_; }
  std::size_t occupied_cells() const { return list_.occupied_cells(); }  // at the last neighbour-list build

  // Threads for the pass over the discs, the pair forces and the neighbour-list builds (1: none).
  // Any count gives the same bits: see threaded_pairs() and NeighbourList::build().
  // Below threaded_from discs (kThreadedFromDiscs) a step runs on one thread; tests lower it to
  // run the threaded loops on small systems.
  void set_threads(int threads, std::size_t threaded_from = kThreadedFromDiscs) {
    threads_ = threads < 1 ? 1 : threads;
    threaded_from_ = threaded_from;
    list_.set_threads(threads_, threaded_from);
  }
  bool threaded(const Discs& d) const { return threads_ > 1 && d.size() >= threaded_from_; }
  int threads() const { return threads_; }
  // Each thread's share of the discs in a threaded step. By default the shares follow how fast
  // each thread went over the last steps (rebalance_threads), so that a core the machine slows
  // down gets fewer discs; fixed shares (one weight per thread, tests) stay as given. Any
  // shares give the same bits.
  void set_thread_shares(std::vector<double> weights) {
    double total = 0;
    for (double w : weights) total += w;
    for (double& w : weights) w /= total;
    share_weight_ = std::move(weights);
    fixed_shares_ = true;
  }

  // Velocity Verlet with integration.contact_onset resolved: the arrays its pass fills with
  // v(t + dt/2) + (dt/2) F(t)/M, the velocity at the force's own time to O(dt^2) (Groot and
  // Warren's lambda = 1), and while read_predicted_velocities(true) the pair loop reads them in
  // place of the half-step velocities, with which a damping force lags by dt/2 (first order).
  VelocityArrays predicted_velocity_arrays(std::size_t n) {
    if (!setup_.predicted_velocities) return {};
    for (auto* v : {&force_vx_, &force_vy_, &force_omega_}) v->resize(n);
    return {force_vx_.data(), force_vy_.data(), force_omega_.data()};
  }
  void read_predicted_velocities(bool on) { read_predicted_ = on && setup_.predicted_velocities; }

  void operator()(Discs& d) {
    evaluate(d, [](std::size_t) {});
  }

  // The forces at the state that prepare(i) leaves disc i in (prepare takes the index, or the
  // DiscLane when the integrator's state is interleaved). prepare runs in the pass over the
  // discs that starts every evaluation (gravity, guards, the neighbour list's displacement
  // test), so an integrator's update of the positions costs no pass of its own. The pair loop
  // follows that pass chunk by chunk: a block of pairs is computed as soon as every disc it
  // reaches has been prepared, while those discs are still in cache (at 10^6 discs a pair loop
  // after the whole pass reads every disc from memory a second time). The contributions reach
  // each disc in list order however the chunks fall: bed pairs, near pairs, far pairs, the wall.
  // The bed pairs come first because they need no disc but their own: they are computed right
  // after their discs' chunk, not in a pass of their own after all discs (at 10^6 discs such a
  // pass would read every bed disc's flow partner from memory again).
  // prepare_streams: the integrator's own per-disc arrays that prepare(i) reads and writes at i
  // (Gear's groups), prefetched ahead of the pass with the discs' arrays (begin_evaluation).
  template <class Prepare>
  void evaluate(Discs& d, Prepare&& prepare, std::span<const PreparedStream> prepare_streams = {}) {
    const std::vector<CandidatePair>& near = list_.pairs();  // the same object after a rebuild
    std::size_t done_blocks = 0;
    PairBlock& b = serial_block_;
    bed_progress_ = {};
    auto follow = [&](std::size_t prepared) {  // discs [0, prepared) are ready
      if (threaded(d)) return;  // the threaded loop runs after the pass
      bed_pairs_before(d, prepared, b);
      const std::size_t blocks = (near.size() + PairBlock::kSize - 1) / PairBlock::kSize;
      for (; done_blocks < blocks; ++done_blocks) {
        const std::size_t first = done_blocks * PairBlock::kSize, last = std::min(near.size(), first + PairBlock::kSize);
        if (prepared < d.size() && static_cast<std::size_t>(near[last - 1].i) + list_.lag() >= prepared) break;
        respond_pairs<FlowPartner>(d, near, first, last, b);
        apply_block<FlowPartner>(d, near, first, b);
      }
    };
    pairs_done_ = false;
    if (threaded(d)) plan_threads(d, static_cast<std::size_t>(threads_));
    const bool moved_far = pass_over_discs<Law::uses_rotation>(d, prepare, follow, prepare_streams, true);
    if (moved_far) {
      // Some disc moved too far: what the stale list gave is dropped, the pairs start over.
      rebuild_list(d);
      restart_forces(d);
      done_blocks = 0;
      bed_progress_ = {};
      if (threaded(d)) plan_threads(d, static_cast<std::size_t>(threads_)), pairs_done_ = false;
      follow(d.size());
    }
    if (threaded(d)) {
      if (!pairs_done_) threaded_pairs(d);
      rebalance_threads(d.size());
    } else {
      follow(d.size());
      far_pairs(d, b);
    }
    add_bed_tally();
    if constexpr (Law::has_history)
      if (setup_.flat_wall) {
        wall_stretch_.resize(d.size(), 0.0);
        for (std::size_t i = 0; i < d.size(); ++i)
          if (!(d.radius[i] - d.y[i] > 0)) wall_stretch_[i] = 0;  // opened (or never closed)
      }
    for_each_wall_contact(d, [&](std::size_t i, std::size_t, const ContactKinematics& c) {
      const ContactResponse r = bed_law_.respond(c);
      if constexpr (Law::has_history) wall_stretch_[i] = r.stretch;
      d.fx[i] += r.fx;
      d.fy[i] += r.fy;
      if constexpr (Law::uses_rotation) d.torque[i] += r.torque_i;
      tally_.power_normal += r.power_normal;
      tally_.power_tangential += r.power_tangential;
    });
  }

  // The pass over the discs (gravity as the starting force, the guard quantities, the neighbour
  // list's test) and then every touching pair handed to visit(i, j, kinematics), with no pair
  // loop: for a method that applies the contact forces its own way (kernel/split_damping.hpp).
  // The extremes are located at once, since such a method changes the state again before the
  // guards are checked.
  template <class Visit>
  void pass_then_visit_contacts(Discs& d, Visit&& visit) {
    if (pass_over_discs<false>(d, [](std::size_t) {}, [](std::size_t) {})) rebuild_list(d);
    locate_extremes(d);
    visit_listed_contacts(d, visit);
  }

  // Elastic energy stored in all contacts at the current positions
  // (docs/model.md#energy-bookkeeping).
  double elastic_energy(const Discs& d) {
    double sum = 0;
    for_each_contact(d, [&](std::size_t, std::size_t, const ContactKinematics& c) {
      sum += law_.normal.elastic_energy(c.overlap);
    });
    return sum + spring_energy();
  }

  // Visits every touching pair (i flow, j flow or n + bed index, or kWall) with its kinematics.
  static constexpr std::size_t kWall = static_cast<std::size_t>(-1);
  template <class Visit>
  void for_each_contact(const Discs& d, Visit&& visit) {
    refresh_list(d);
    visit_listed_contacts(d, visit);
  }

  // Every touching contact of the state `d` with the force the law gives there: what the
  // coarse-grained stress and the contact output read. The springs keep the stretches the last
  // step left them (no step is taken here: a law with history is asked with dt = 0, as at an
  // integrator's start), so the forces are those of the state as it stands.
  void collect_contacts(const Discs& d, ContactList& out) {
    refresh_list(d);
    out.clear();
    Law law = law_;
    if constexpr (Law::has_history) law.friction.dt = 0, law.friction.inv_dt = 0;
    if constexpr (Law::has_rolling) law.rolling.inv_dt = 0;
    const Law bed_law = bed_law_of(law, setup_.bed_friction);
    auto add = [&](std::size_t i, std::int32_t partner, PartnerKind kind, const ContactKinematics& c, double branch) {
      const ContactResponse r = (kind == PartnerKind::disc ? law : bed_law).respond(c);
      Contact k;
      k.i = static_cast<std::int32_t>(i), k.partner = partner, k.kind = kind;
      k.nx = c.nx, k.ny = c.ny, k.overlap = c.overlap;
      k.fx = r.fx, k.fy = r.fy;
      k.normal_force = r.fx * c.nx + r.fy * c.ny;
      k.tangential_force = -r.fx * c.ny + r.fy * c.nx;
      k.branch_x = branch * c.nx, k.branch_y = branch * c.ny;
      out.push_back(k);
    };
    FoundContact f;
    for (const auto* flow : {&list_.pairs(), &list_.far_pairs()}) {
      const double* stretch = nullptr;
      if constexpr (Law::has_history) stretch = stretches_of(*flow).data();
      for (std::size_t q = 0; q < flow->size(); ++q)
        if (pair_contact<FlowPartner>(d, (*flow)[q], f)) {
          if constexpr (Law::has_history) f.c.stretch = stretch[q];
          // Centre to centre, whatever lever the law reads (lever_arm).
          add(f.i, static_cast<std::int32_t>(f.j), PartnerKind::disc, f.c, d.radius[f.i] + d.radius[f.j] - f.c.overlap);
        }
    }
    const double* bed_stretch = nullptr;
    if constexpr (Law::has_history) bed_stretch = stretches_of(list_.bed_pairs()).data();
    for (std::size_t q = 0; q < list_.bed_pairs().size(); ++q)
      if (pair_contact<BedPartner>(d, list_.bed_pairs()[q], f)) {
        if constexpr (Law::has_history) f.c.stretch = bed_stretch[q];
        // contact point to centre
        add(f.i, static_cast<std::int32_t>(f.j), PartnerKind::bed, f.c, contact_lever(d.radius[f.i], f.c.overlap));
      }
    for_each_wall_contact(d, [&](std::size_t i, std::size_t, const ContactKinematics& c) {
      add(i, -1, PartnerKind::wall, c, contact_lever(d.radius[i], c.overlap));
    });
  }

  // As for_each_contact, on the list as it stands (the caller has refreshed it).
  template <class Visit>
  void visit_listed_contacts(const Discs& d, Visit&& visit) {
    const std::size_t n = d.size();
    FoundContact f;
    for (const auto* flow : {&list_.pairs(), &list_.far_pairs()})
      for (std::size_t q = 0; q < flow->size(); ++q)
        if (pair_contact<FlowPartner>(d, (*flow)[q], f)) {
          note_overlap(f.c.overlap, f.min_radius, f.i, f.j);
          visit(f.i, f.j, f.c);
        }
    for (std::size_t q = 0; q < list_.bed_pairs().size(); ++q)
      if (pair_contact<BedPartner>(d, list_.bed_pairs()[q], f)) {
        note_overlap(f.c.overlap, f.min_radius, f.i, n + f.j);
        visit(f.i, n + f.j, f.c);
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
                          lever_arm(d.radius[i], overlap, setup_.lever_overlap_share), 0.0,
                          bed_effective_mass(d.mass[i])};
      if constexpr (Law::has_history) c.stretch = i < wall_stretch_.size() ? wall_stretch_[i] : 0.0;
      if constexpr (Law::has_rolling) c.rolling_radius = d.radius[i], c.rolling_inertia = d.inertia[i];
      visit(i, kWall, c);
    }
  }

 private:
  // What a pair's partner j is: another flow disc (moves, takes the reaction) or a bed disc
  // (fixed, counts with the bed mass in eq. 7). A type each, so neither loop branches on it.
  struct FlowPartner {
    static constexpr bool moves = true;
    static double x(const Discs& d, const BedDiscs&, std::size_t j) { return d.x[j]; }
    static double y(const Discs& d, const BedDiscs&, std::size_t j) { return d.y[j]; }
    static double radius(const Discs& d, const BedDiscs&, std::size_t j) { return d.radius[j]; }
  };
  struct BedPartner {
    static constexpr bool moves = false;
    static double x(const Discs&, const BedDiscs& b, std::size_t k) { return b.x[k]; }
    static double y(const Discs&, const BedDiscs& b, std::size_t k) { return b.y[k]; }
    static double radius(const Discs&, const BedDiscs& b, std::size_t k) { return b.radius[k]; }
  };

  // Kinematics of a touching pair (eqs. 3, 6, 7) from its separation dx, dy (j to i) and the
  // square of it; the velocities and the mass are read only for touching pairs.
  template <class Partner>
  [[gnu::always_inline]] ContactKinematics touching_kinematics(const Discs& d, std::size_t i, std::size_t j, double dx,
                                                               double dy, double dist2, double reach,
                                                               double rj) const {
    double vxj = 0, vyj = 0, wj = 0, m_eff;
    if constexpr (Partner::moves) {
      vxj = d.vx[j], vyj = d.vy[j];
      if constexpr (Law::uses_rotation) wj = d.omega[j];
      m_eff = effective_mass(d.mass[i], d.mass[j]);
    } else {
      m_eff = bed_effective_mass(d.mass[i]);
    }
    const double dist = std::sqrt(dist2);
    const double inv_dist = 1.0 / dist;
    const double overlap = reach - dist;
    ContactKinematics c{dx * inv_dist, dy * inv_dist, overlap, d.vx[i] - vxj, d.vy[i] - vyj,
                        Law::uses_rotation ? d.omega[i] : 0.0, wj,
                        lever_arm(d.radius[i], overlap, setup_.lever_overlap_share),
                        lever_arm(rj, overlap, setup_.lever_overlap_share), m_eff};
    if constexpr (Law::has_rolling) {
      c.rolling_radius = d.radius[i] * rj / (d.radius[i] + rj);
      c.rolling_inertia = Partner::moves ? effective_mass(d.inertia[i], d.inertia[j]) : d.inertia[i];
    }
    return c;
  }

  // Separation of candidate pair p; true if it touches (coincident centres have no normal and
  // are left to the overlap guard).
  template <class Partner>
  [[gnu::always_inline]] bool separation(const Discs& d, const CandidatePair& p, double& dx, double& dy,
                                         double& dist2, double& reach, double& rj) const {
    rj = Partner::radius(d, bed_, p.j);
    dx = d.x[p.i] - Partner::x(d, bed_, p.j);  // both within a step of [0, L]: one image shift at most
    const double half = 0.5 * setup_.length;
    dx = dx > half ? dx - setup_.length : (dx < -half ? dx + setup_.length : dx);
    dy = d.y[p.i] - Partner::y(d, bed_, p.j);
    reach = d.radius[p.i] + rj;
    dist2 = dx * dx + dy * dy;
    return (dist2 < reach * reach) & (dist2 != 0);  // no short circuit: a branch-free mask
  }

  struct FoundContact {
    std::size_t i = 0, j = 0;  // j: the partner's index in its own list (flow or bed)
    ContactKinematics c{};
    double min_radius = 0;
  };
  template <class Partner>
  bool pair_contact(const Discs& d, const CandidatePair& p, FoundContact& out) const {
    double dx, dy, dist2, reach, rj;
    if (!separation<Partner>(d, p, dx, dy, dist2, reach, rj)) return false;
    out.i = p.i, out.j = p.j;
    out.min_radius = std::min(d.radius[p.i], rj);
    out.c = touching_kinematics<Partner>(d, p.i, p.j, dx, dy, dist2, reach, rj);
    return true;
  }

  // The pair loop in two stages over blocks of the list. (1) Every candidate of the block gets
  // its response, with no branch and no compaction: a pair that does not touch is computed at
  // zero overlap and its response masked to zero. With the partner's kind and the law fixed at
  // compile time, this is straight-line arithmetic on gathered loads that the compiler turns
  // into SIMD (square roots and the division included). (2) The responses are added to both
  // discs in list order: the only stage that writes the discs, and the one that fixes the
  // summation order (adding a masked zero changes no sum).
  struct PairBlock {
    static constexpr std::size_t kSize = 256;
    std::size_t count = 0;
    double fx[kSize], fy[kSize], torque_i[kSize], torque_j[kSize];
    double power_normal[kSize], power_tangential[kSize];
    double overlap[kSize], min_radius[kSize];
    // The block's share of the tallies (block_tally), summed in a fixed order.
    double power_normal_sum = 0, power_tangential_sum = 0, max_overlap_ratio = 0;
    std::size_t max_at = 0;  // == count: no overlap in the block
  };
  template <class Each>
  static void for_each_block(std::size_t count, Each&& each) {
    for (std::size_t first = 0; first < count; first += PairBlock::kSize)
      each(first, std::min(count, first + PairBlock::kSize));
  }

  // respond_block with or without the uniform-disc constants, chosen per block (a branch
  // that goes the same way all run, outside the loop).
  template <class Partner>
  void respond_pairs(const Discs& d, const std::vector<CandidatePair>& pairs, std::size_t first, std::size_t last,
                     PairBlock& b) {
    double* stretch = nullptr;  // the block's springs (laws with history)
    if constexpr (Law::has_history) stretch = stretches_of(pairs).data() + first;
    if (setup_.onset_half_window > 0)
      respond_resolved<Partner>(d, pairs, first, last, b, stretch);
    else if (uniform_)
      respond_block<Partner, true, false>(d, pairs, first, last, b, stretch);
    else
      respond_block<Partner, false, false>(d, pairs, first, last, b, stretch);
  }
  // The resolved onset's loops out of line, so that the sampled ones are compiled as alone.
  template <class Partner>
  [[gnu::noinline]] void respond_resolved(const Discs& d, const std::vector<CandidatePair>& pairs, std::size_t first,
                                          std::size_t last, PairBlock& b, double* stretch) const {
    if (uniform_)
      respond_block<Partner, true, true>(d, pairs, first, last, b, stretch);
    else
      respond_block<Partner, false, true>(d, pairs, first, last, b, stretch);
  }

  // Resolved (integration.contact_onset): pairs apart but within a step's reach of touching get
  // their damping's share (onset_damping_share), and the velocities may be the predicted ones.
  template <class Partner, bool Uniform, bool Resolved>
  void respond_block(const Discs& d, const std::vector<CandidatePair>& pairs, std::size_t first, std::size_t last,
                     PairBlock& b, double* __restrict stretch) const {
    const CandidatePair* __restrict pair = pairs.data() + first;
    const double* __restrict inertia = d.inertia.data();
    const double uniform_inertia = uniform_inertia_;
    const double* __restrict xi = d.x.data();
    const double* __restrict yi = d.y.data();
    const double* __restrict ri = d.radius.data();
    const bool predicted = Resolved && read_predicted_;
    const double* __restrict vxi = predicted ? force_vx_.data() : d.vx.data();
    const double* __restrict vyi = predicted ? force_vy_.data() : d.vy.data();
    const double* __restrict wi = Law::uses_rotation ? (predicted ? force_omega_.data() : d.omega.data()) : nullptr;
    const double onset_h = setup_.onset_half_window;
    const double* __restrict mi = d.mass.data();
    const double* __restrict xj = Partner::moves ? d.x.data() : bed_.x.data();
    const double* __restrict yj = Partner::moves ? d.y.data() : bed_.y.data();
    const double* __restrict rj = Partner::moves ? d.radius.data() : bed_.radius.data();
    // Locals, not members: the stores into the block could alias `this` as far as the compiler
    // knows, which would reload every constant per candidate and keep the loop scalar.
    const Law law = Partner::moves ? law_ : bed_law_;
    const double lever_share = setup_.lever_overlap_share;
    const bool bed_infinite_mass = setup_.bed_infinite_mass;
    const double bed_mass = setup_.bed_mass;
    const double length = setup_.length, half = 0.5 * setup_.length;
    // Uniform: one radius and one mass for every flow disc, so that none of them is gathered.
    const double radius = uniform_radius_, mass = uniform_mass_;
    auto radius_i = [&](std::size_t i) { return Uniform ? radius : ri[i]; };
    auto radius_j = [&](std::size_t j) { return Uniform && Partner::moves ? radius : rj[j]; };
    auto mass_of = [&](std::size_t i) { return Uniform ? mass : mi[i]; };
    double* __restrict out_fx = b.fx;
    double* __restrict out_fy = b.fy;
    double* __restrict out_torque_i = b.torque_i;
    double* __restrict out_torque_j = b.torque_j;
    double* __restrict out_power_normal = b.power_normal;
    double* __restrict out_power_tangential = b.power_tangential;
    double* __restrict out_overlap = b.overlap;
    double* __restrict out_min_radius = b.min_radius;
    const std::size_t count = last - first;
    b.count = count;
#pragma GCC ivdep  // the block's arrays are written only here and never read in this loop
    for (std::size_t k = 0; k < count; ++k) {
      // separation() and touching_kinematics() again, on the local pointers the vectoriser needs.
      const std::size_t i = pair[k].i, j = pair[k].j;
      double dx = xi[i] - xj[j];  // both within a step of [0, L]: one image shift at most
      dx = dx > half ? dx - length : (dx < -half ? dx + length : dx);
      const double dy = yi[i] - yj[j];
      const double reach = radius_i(i) + radius_j(j);
      const double dist2 = dx * dx + dy * dy;
      // Coincident centres have no normal: left to the overlap guard, like a pair apart.
      const bool touching = (dist2 < reach * reach) & (dist2 != 0);
      // Resolved: the true distance of a pair apart too, for how far it is from touching.
      const double dist = std::sqrt(Resolved ? (dist2 != 0 ? dist2 : reach * reach) : (touching ? dist2 : reach * reach));
      const double inv_dist = 1.0 / dist;
      const double signed_overlap = reach - dist;
      const double overlap = Resolved ? (touching ? signed_overlap : 0.0) : signed_overlap;  // 0 when not touching
      double vxj = 0, vyj = 0, wj = 0, m_eff;
      if constexpr (Partner::moves) {
        vxj = vxi[j], vyj = vyi[j];
        if constexpr (Law::uses_rotation) wj = wi[j];
        m_eff = effective_mass(mass_of(i), mass_of(j));
      } else {
        m_eff = bed_infinite_mass ? mass_of(i) : effective_mass(mass_of(i), bed_mass);
      }
      ContactKinematics c{dx * inv_dist, dy * inv_dist, overlap, vxi[i] - vxj, vyi[i] - vyj,
                          Law::uses_rotation ? wi[i] : 0.0, wj,
                          lever_arm(radius_i(i), overlap, lever_share), lever_arm(radius_j(j), overlap, lever_share),
                          m_eff};
      // What has a force: a touching pair, and resolved also one that touches within the step,
      // whose overlap reaches above 0 in the window (a test on doubles: a select between two
      // masks keeps GCC 12 from vectorising the loop).
      bool acts = touching;
      if constexpr (Resolved) {
        const double rate = -(c.dvx * c.nx + c.dvy * c.ny);
        c.damping_share = onset_damping_share(signed_overlap, rate, onset_h);
        c.touching_share = touching ? 1.0 : 0.0;
        acts = (dist2 != 0) & (signed_overlap + onset_h * std::abs(rate) > 0);
      }
      if constexpr (Law::has_history) c.stretch = stretch[k];
      if constexpr (Law::has_rolling) {
        auto inertia_of = [&](std::size_t q) { return Uniform ? uniform_inertia : inertia[q]; };
        c.rolling_radius = radius_i(i) * radius_j(j) / (radius_i(i) + radius_j(j));
        c.rolling_inertia = Partner::moves ? effective_mass(inertia_of(i), inertia_of(j)) : inertia_of(i);
      }
      const ContactResponse r = law.respond(c);
      if constexpr (Law::has_history) stretch[k] = touching ? r.stretch : 0.0;  // an open contact has no spring
      out_fx[k] = acts ? r.fx : 0.0;
      out_fy[k] = acts ? r.fy : 0.0;
      out_torque_i[k] = acts ? r.torque_i : 0.0;
      out_torque_j[k] = acts ? r.torque_j : 0.0;
      out_power_normal[k] = acts ? r.power_normal : 0.0;
      out_power_tangential[k] = acts ? r.power_tangential : 0.0;
      out_overlap[k] = touching ? overlap : 0.0;
      out_min_radius[k] = std::min(radius_i(i), radius_j(j));
    }
    block_tally(b);
  }

  // Eight lanes' sums added in a fixed tree: the same bits whoever summed the lanes.
  static double lane_sum(const double* v) { return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7])); }

  // The loss rates summed over the block in eight lanes (lane k mod 8, then a fixed tree: the
  // same bits whoever computes the block), and the block's largest overlap ratio with its first
  // pair, also in lanes, comparing ratios cross-multiplied (radii > 0) to need no division.
  // Written in GCC's vector types: the compiler does not vectorise the lanes as a loop.
  static void block_tally(PairBlock& b) {
    constexpr std::size_t kTallyLanes = 8;
    using Lanes = double __attribute__((vector_size(kTallyLanes * sizeof(double))));
    auto load = [](const double* from) {
      Lanes v;
      std::memcpy(&v, from, sizeof v);
      return v;
    };
    Lanes normal{}, tangential{}, best_overlap{}, best_at{};
    Lanes best_radius = Lanes{} + 1.0;
    const Lanes lane_index = {0, 1, 2, 3, 4, 5, 6, 7};
    best_at += static_cast<double>(b.count);
    std::size_t k = 0;
    for (; k + kTallyLanes <= b.count; k += kTallyLanes) {
      normal += load(b.power_normal + k);
      tangential += load(b.power_tangential + k);
      const Lanes overlap = load(b.overlap + k), radius = load(b.min_radius + k);
      const auto larger = overlap * best_radius > best_overlap * radius;
      best_overlap = larger ? overlap : best_overlap;
      best_radius = larger ? radius : best_radius;
      best_at = larger ? lane_index + static_cast<double>(k) : best_at;
    }
    double n[kTallyLanes], t[kTallyLanes], o[kTallyLanes], r[kTallyLanes], at[kTallyLanes];
    std::memcpy(n, &normal, sizeof n), std::memcpy(t, &tangential, sizeof t);
    std::memcpy(o, &best_overlap, sizeof o), std::memcpy(r, &best_radius, sizeof r), std::memcpy(at, &best_at, sizeof at);
    for (std::size_t l = 0; k < b.count; ++k, ++l) {
      n[l] += b.power_normal[k], t[l] += b.power_tangential[k];
      if (b.overlap[k] * r[l] > o[l] * b.min_radius[k]) o[l] = b.overlap[k], r[l] = b.min_radius[k], at[l] = static_cast<double>(k);
    }
    b.power_normal_sum = lane_sum(n);
    b.power_tangential_sum = lane_sum(t);
    // The lanes' winners: the largest ratio, the earliest pair among equals.
    std::size_t lane = 0;
    for (std::size_t l = 1; l < kTallyLanes; ++l) {
      const double ahead = o[l] * r[lane] - o[lane] * r[l];
      if (ahead > 0 || (ahead == 0 && at[l] < at[lane])) lane = l;
    }
    b.max_overlap_ratio = o[lane] / r[lane];
    b.max_at = static_cast<std::size_t>(at[lane]);
  }

  // A block's tallies (block_tally), kept apart from its responses for the blocks the threads
  // compute and apply at once (threaded_pairs).
  struct BlockTally {
    double power_normal_sum = 0, power_tangential_sum = 0, max_overlap_ratio = 0;
    std::size_t max_at = 0, count = 0;
  };
  static BlockTally tally_of(const PairBlock& b) {
    return {b.power_normal_sum, b.power_tangential_sum, b.max_overlap_ratio, b.max_at, b.count};
  }

  // A block's tallies into the step's, in block order.
  template <class Partner>
  void add_block_tally(const Discs& d, const std::vector<CandidatePair>& pairs, std::size_t first, const BlockTally& b) {
    tally_.power_normal += b.power_normal_sum;
    tally_.power_tangential += b.power_tangential_sum;
    if (b.max_at < b.count && b.max_overlap_ratio > tally_.max_overlap_ratio) {
      const CandidatePair& p = pairs[first + b.max_at];
      tally_.max_overlap_ratio = b.max_overlap_ratio;
      tally_.overlap_i = p.i, tally_.overlap_j = Partner::moves ? p.j : d.size() + p.j;
    }
  }

  // The block's responses added to its discs (to those in [own_from, own_to) only when Owned:
  // each thread then writes its own discs, in the order the serial loop does), and its
  // tallies to the step's when Tally (not when Owned: the caller adds them in block order; nor
  // for the bed pairs, which keep their own: bed_pairs_before). Kept out of line (one call per
  // block of 256 pairs) so that a profile shows the accumulation apart from the pass.
  template <class Partner, bool Owned = false, bool Tally = !Owned>
  [[gnu::noinline]] void apply_block(Discs& d, const std::vector<CandidatePair>& pairs, std::size_t first, const PairBlock& b,
                   std::size_t own_from = 0, std::size_t own_to = 0) {
    const CandidatePair* __restrict pair = pairs.data() + first;
    double* __restrict fx = d.fx.data();
    double* __restrict fy = d.fy.data();
    double* __restrict torque = d.torque.data();
    auto own = [own_from, own_to](std::size_t disc) { return !Owned || (disc >= own_from && disc < own_to); };
    // The list is sorted by i: disc i's responses within the block are summed in registers
    // and added to it once, instead of a load-add-store chain through memory per pair.
    std::size_t run_i = b.count > 0 ? pair[0].i : 0;
    double run_fx = 0, run_fy = 0, run_torque = 0;
    auto close_run = [&] {
      if (!own(run_i)) return;
      fx[run_i] += run_fx, fy[run_i] += run_fy;
      if constexpr (Law::uses_rotation) torque[run_i] += run_torque;
    };
    for (std::size_t k = 0; k < b.count; ++k) {
      const std::size_t i = pair[k].i, j = pair[k].j;
      if (i != run_i) {
        close_run();
        run_i = i, run_fx = 0, run_fy = 0, run_torque = 0;
      }
      run_fx += b.fx[k];
      run_fy += b.fy[k];
      if constexpr (Law::uses_rotation) run_torque += b.torque_i[k];
      if constexpr (Partner::moves) {
        if (own(j)) {
          fx[j] -= b.fx[k];
          fy[j] -= b.fy[k];
          if constexpr (Law::uses_rotation) torque[j] += b.torque_j[k];
        }
      }
    }
    if (b.count > 0) close_run();
    if constexpr (Tally) add_block_tally<Partner>(d, pairs, first, tally_of(b));
  }

  // Threads: each thread owns a range of discs and adds to them, in list order, what the
  // serial loop adds: bed pairs, near pairs, far pairs. The near blocks within a lag of a
  // boundary between two ranges reach discs of both (kept blocks): each thread first prepares
  // the discs of its range that kept blocks reach (its zones) and adds their bed pairs; then the
  // kept blocks are computed, in parallel, and each thread adds, to its own discs and in list
  // order, the kept blocks at the start of its range, then the blocks whose discs are all its
  // own, each as soon as its pass over the rest of its discs has prepared them (follow_own, as
  // the serial loop follows the pass, while the discs are in cache), then the kept blocks at the
  // end of its range. The far pairs are computed after every pass and added last. So every disc
  // receives the same responses in the same order as in the serial loop, and any thread count
  // and shares give identical bits. The tallies are summed at the end, the blocks' in block
  // order and the bed pairs' loss rates, kept per pair, in the serial loop's lanes
  // (bed_pairs_before). All of it runs in the pass's parallel region; after a rebuild of the
  // list (a disc moved too far in the pass) it runs again after the pass (threaded_pairs).
  struct ThreadPlan {
    std::size_t own_from = 0, own_to = 0;      // its discs
    std::size_t zone_to = 0, zone_from = 0;    // its zones: [own_from, zone_to) and [zone_from, own_to)
    // The near blocks that reach its discs, [from_block, to_block): kept ones, then its own ones
    // [early_from, early_to), then kept ones.
    std::size_t from_block = 0, to_block = 0, early_from = 0, early_to = 0;
    std::size_t next_early = 0;  // the first of its own blocks not yet added
    // Its bed pairs [first_bed, bed_end), those of its first zone ending at bed_zone_to, those of
    // its last starting at bed_zone_from; next_bed: the first between them not yet added.
    std::size_t first_bed = 0, bed_zone_to = 0, bed_zone_from = 0, bed_end = 0, next_bed = 0;
    bool zones_done = false, leading_done = false, trailing_done = false;
  };

  // The threads' ranges and blocks for this step, before the pass.
  void plan_threads(const Discs& d, std::size_t team) {
    const std::vector<CandidatePair>& near = list_.pairs();
    const std::vector<CandidatePair>& bed = list_.bed_pairs();
    constexpr std::size_t kSize = PairBlock::kSize;
    const std::size_t n = d.size();
    const std::size_t near_blocks = (near.size() + kSize - 1) / kSize;
    const std::size_t far_blocks = (list_.far_pairs().size() + kSize - 1) / kSize;
    const std::size_t lag = list_.lag();
    if constexpr (Law::has_history) stretches_of(near), stretches_of(list_.far_pairs()), stretches_of(bed);  // sized before sharing
    near_tally_.resize(near_blocks);
    bed_power_normal_.resize(bed.size());
    bed_power_tangential_.resize(bed.size());
    auto first_pair_at = [](const std::vector<CandidatePair>& pairs, std::size_t disc) {
      return static_cast<std::size_t>(
          std::lower_bound(pairs.begin(), pairs.end(), disc,
                           [](const CandidatePair& p, std::size_t v) { return p.i < v; }) - pairs.begin());
    };
    auto block_end = [&](std::size_t k) { return std::min(near.size(), (k + 1) * kSize); };
    auto lowest = [&](std::size_t k) -> std::size_t { return near[k * kSize].i; };
    auto highest = [&](std::size_t k) -> std::size_t { return near[block_end(k) - 1].i; };
    // slot_of_[k]: block k's place among the kept blocks (kept_blocks_), or kComputedInPlace.
    std::vector<std::size_t> bounds(team + 1);
    for (std::size_t t = 0; t <= team; ++t) bounds[t] = share_start(t, team, n);
    slot_of_.assign(near_blocks, kComputedInPlace);
    kept_blocks_.clear();
    for (std::size_t k = 0; k < near_blocks; ++k)
      for (std::size_t t = 1; t < team; ++t) {
        const std::size_t boundary = bounds[t];
        if (highest(k) + lag >= boundary && lowest(k) < boundary + lag) {
          slot_of_[k] = kept_blocks_.size();
          kept_blocks_.push_back(k);
          break;
        }
      }
    kept_computed_ = false;
    if (blocks_.size() < kept_blocks_.size() + far_blocks) blocks_.resize(kept_blocks_.size() + far_blocks);
    if (thread_blocks_.size() < team) thread_blocks_.resize(team);
    bed_maxima_.assign(team, BedProgress{});
    plans_.assign(team, ThreadPlan{});
    for (std::size_t me = 0; me < team; ++me) {
      ThreadPlan& p = plans_[me];
      p.own_from = bounds[me], p.own_to = bounds[me + 1];
      // Pairs reaching disc own_from have i >= own_from - lag; those of own_to and beyond
      // start at the first pair with i >= own_to. A thread's kept blocks come first and last.
      p.from_block = first_pair_at(near, p.own_from > lag ? p.own_from - lag : 0) / kSize;
      p.to_block = std::min(near_blocks, (first_pair_at(near, p.own_to) + kSize - 1) / kSize);
      std::size_t k = p.from_block, reach = p.own_from;  // one past the highest disc the leading blocks reach
      for (; k < p.to_block && slot_of_[k] != kComputedInPlace; ++k)
        for (std::size_t q = k * kSize; q < block_end(k); ++q) reach = std::max<std::size_t>(reach, near[q].j + 1);
      p.early_from = p.next_early = k;
      while (k < p.to_block && slot_of_[k] == kComputedInPlace) ++k;
      p.early_to = k;
      p.zone_to = std::min(reach, p.own_to);
      p.zone_from = k < p.to_block ? std::clamp<std::size_t>(lowest(k), p.zone_to, p.own_to) : p.own_to;
      p.first_bed = first_pair_at(bed, p.own_from);
      p.bed_zone_to = p.next_bed = first_pair_at(bed, p.zone_to);
      p.bed_zone_from = first_pair_at(bed, p.zone_from);
      p.bed_end = first_pair_at(bed, p.own_to);
    }
  }

  // Bed pairs [first, end) of thread me's discs, in blocks that keep a disc's pairs together.
  void thread_bed_pairs(Discs& d, std::size_t me, std::size_t first, std::size_t end) {
    const std::vector<CandidatePair>& bed = list_.bed_pairs();
    PairBlock& mine = thread_blocks_[me];
    BedProgress& bed_max = bed_maxima_[me];
    while (first < end) {
      const std::size_t last = bed_block_end(bed, first, end);
      respond_pairs<BedPartner>(d, bed, first, last, mine);
      std::copy(mine.power_normal, mine.power_normal + mine.count, bed_power_normal_.data() + first);
      std::copy(mine.power_tangential, mine.power_tangential + mine.count, bed_power_tangential_.data() + first);
      // The zones' pairs go before those between them: among equal ratios the first pair stays.
      const std::size_t at = first + mine.max_at;
      if (mine.max_at < mine.count &&
          (mine.max_overlap_ratio > bed_max.max_overlap_ratio ||
           (mine.max_overlap_ratio == bed_max.max_overlap_ratio && at < bed_max.overlap_pair))) {
        bed_max.max_overlap_ratio = mine.max_overlap_ratio;
        bed_max.overlap_i = bed[at].i, bed_max.overlap_j = d.size() + bed[at].j;
        bed_max.overlap_pair = at;
      }
      apply_block<BedPartner, false, false>(d, bed, first, mine);
      first = last;
    }
  }

  // Thread me's zones' bed pairs (their discs prepared).
  void zone_bed_pairs(Discs& d, std::size_t me) {
    ThreadPlan& p = plans_[me];
    if (p.zones_done) return;
    thread_bed_pairs(d, me, p.first_bed, p.bed_zone_to);
    thread_bed_pairs(d, me, p.bed_zone_from, p.bed_end);
    p.zones_done = true;
  }

  // Thread me's bed pairs between its zones and its own blocks that discs [zone_to, prepared)
  // make ready, in list order (its pass calls it after each chunk, as the serial loop's follow).
  void follow_own(Discs& d, std::size_t me, std::size_t prepared) {
    const std::vector<CandidatePair>& near = list_.pairs();
    const std::vector<CandidatePair>& bed = list_.bed_pairs();
    constexpr std::size_t kSize = PairBlock::kSize;
    ThreadPlan& p = plans_[me];
    PairBlock& mine = thread_blocks_[me];
    std::size_t ready = p.next_bed;
    while (ready < p.bed_zone_from && bed[ready].i < prepared) ++ready;
    thread_bed_pairs(d, me, p.next_bed, ready);
    p.next_bed = ready;
    const std::size_t lag = list_.lag();
    for (; p.next_early < p.early_to; ++p.next_early) {
      const std::size_t first = p.next_early * kSize, last = std::min(near.size(), first + kSize);
      if (prepared < p.zone_from && static_cast<std::size_t>(near[last - 1].i) + lag >= prepared) break;
      respond_pairs<FlowPartner>(d, near, first, last, mine);
      near_tally_[p.next_early] = tally_of(mine);
      apply_block<FlowPartner, false, false>(d, near, first, mine);
    }
  }

  // Thread me's kept blocks [from_block, to_block), to its own discs.
  void add_kept(Discs& d, std::size_t me, std::size_t from_block, std::size_t to_block) {
    const std::vector<CandidatePair>& near = list_.pairs();
    const ThreadPlan& p = plans_[me];
    for (std::size_t k = from_block; k < to_block; ++k)
      apply_block<FlowPartner, true>(d, near, k * PairBlock::kSize, blocks_[slot_of_[k]], p.own_from, p.own_to);
  }

  // The kept blocks' responses, shared among the threads of a parallel region.
  void compute_kept_blocks(const Discs& d) {
    const std::vector<CandidatePair>& near = list_.pairs();
    constexpr std::size_t kSize = PairBlock::kSize;
#pragma omp for schedule(static)
    for (long q = 0; q < static_cast<long>(kept_blocks_.size()); ++q) {
      const auto slot = static_cast<std::size_t>(q);
      const std::size_t k = kept_blocks_[slot], first = k * kSize;
      respond_pairs<FlowPartner>(d, near, first, std::min(near.size(), first + kSize), blocks_[slot]);
      near_tally_[k] = tally_of(blocks_[slot]);
    }
  }

  // After the pass: what it left of the steps above (everything after a rebuild), the far
  // pairs, the tallies.
  void threaded_pairs(Discs& d) {
#pragma omp parallel num_threads(threads_)
    {
      const auto team = static_cast<std::size_t>(omp_get_num_threads());
      const auto me = static_cast<std::size_t>(omp_get_thread_num());
#pragma omp single
      if (plans_.size() != team) plan_threads(d, team);  // fewer threads than asked for: planned anew
      if (!kept_computed_) compute_kept_blocks(d);
      const double owned_start = omp_get_wtime();
      ThreadPlan& plan = plans_[me];
      zone_bed_pairs(d, me);
      if (!plan.leading_done) add_kept(d, me, plan.from_block, plan.early_from);
      follow_own(d, me, plan.own_to);
      if (!plan.trailing_done) add_kept(d, me, plan.early_to, plan.to_block);
      busy_seconds_[me] += omp_get_wtime() - owned_start;
#pragma omp barrier
      finish_threaded_pairs(d, me, team);
    }
  }

  // Inside a parallel region, once every thread has added its near pairs: the far pairs, computed
  // and then added by each thread to its own discs, and the tallies, each sum in its fixed
  // order, the flow blocks' and the bed lanes' side by side.
  void finish_threaded_pairs(Discs& d, std::size_t me, std::size_t team) {
    const std::vector<CandidatePair>& near = list_.pairs();
    const std::vector<CandidatePair>& far = list_.far_pairs();
    const std::vector<CandidatePair>& bed = list_.bed_pairs();
    constexpr std::size_t kSize = PairBlock::kSize;
    const std::size_t near_blocks = (near.size() + kSize - 1) / kSize;
    const std::size_t far_blocks = (far.size() + kSize - 1) / kSize;
    const std::size_t kept = kept_blocks_.size();
#pragma omp for schedule(static)
    for (long q = 0; q < static_cast<long>(far_blocks); ++q) {
      const std::size_t first = static_cast<std::size_t>(q) * kSize;
      respond_pairs<FlowPartner>(d, far, first, std::min(far.size(), first + kSize), blocks_[kept + static_cast<std::size_t>(q)]);
    }
    const ThreadPlan& plan = plans_[me];
    for (std::size_t f = 0; f < far_blocks; ++f)
      apply_block<FlowPartner, true>(d, far, f * kSize, blocks_[kept + f], plan.own_from, plan.own_to);
#pragma omp single nowait
    pairs_done_ = true;
#pragma omp sections
    {
#pragma omp section
      {
        for (std::size_t k = 0; k < near_blocks; ++k)
          add_block_tally<FlowPartner>(d, near, k * kSize, near_tally_[k]);
        for (std::size_t f = 0; f < far_blocks; ++f)
          add_block_tally<FlowPartner>(d, far, f * kSize, tally_of(blocks_[kept + f]));
      }
#pragma omp section
      {
        BedProgress& g = bed_progress_;
        for (std::size_t q = 0; q < bed.size(); ++q) g.normal[q % 8] += bed_power_normal_[q];
        for (const BedProgress& m : bed_maxima_)  // in list order; the first of equal ratios stays
          if (m.max_overlap_ratio > g.max_overlap_ratio)
            g.max_overlap_ratio = m.max_overlap_ratio, g.overlap_i = m.overlap_i, g.overlap_j = m.overlap_j;
        g.next = bed.size();
      }
#pragma omp section
      {
        for (std::size_t q = 0; q < bed.size(); ++q) bed_progress_.tangential[q % 8] += bed_power_tangential_[q];
      }
    }
  }
  static constexpr std::size_t kComputedInPlace = static_cast<std::size_t>(-1);

  // Where thread t's share of discs [0, n) starts, of a team of `team` (share_start(team) = n).
  std::size_t share_start(std::size_t t, std::size_t team, std::size_t n) const {
    if (t == 0) return 0;
    if (t >= team) return n;
    if (share_weight_.size() != team) return n * t / team;
    double before = 0;
    for (std::size_t k = 0; k < t; ++k) before += share_weight_[k];
    return std::min(n, static_cast<std::size_t>(before * static_cast<double>(n)));
  }
  // After a threaded step: each share moves a fifth of the way towards the one that would have
  // made the threads' times equal, the discs a thread went over per second of its pass and its
  // own pairs (the kept blocks, the tallies and the waits are not counted). A share stays
  // between a quarter and twice an equal one, so that one slow step cannot starve a thread.
  void rebalance_threads(std::size_t n) {
    const std::size_t team = plans_.size();  // the step's team (plan_threads)
    if (fixed_shares_ || team < 2 || n == 0) return;
    std::vector<double>& rate = busy_seconds_;  // becomes discs per second
    double total = 0;
    for (std::size_t t = 0; t < team; ++t) {
      const auto discs = static_cast<double>(plans_[t].own_to - plans_[t].own_from);
      if (!(rate[t] > 0) || discs == 0) return;
      rate[t] = discs / rate[t];
      total += rate[t];
    }
    if (share_weight_.size() != team) share_weight_.assign(team, 1.0 / static_cast<double>(team));
    const double equal = 1.0 / static_cast<double>(team);
    double sum = 0;
    for (std::size_t t = 0; t < team; ++t) {
      const double w = 0.8 * share_weight_[t] + 0.2 * rate[t] / total;
      share_weight_[t] = std::clamp(w, 0.25 * equal, 2.0 * equal);
      sum += share_weight_[t];
    }
    for (double& w : share_weight_) w /= sum;
  }

  // The far pairs (few), serially, after the near ones.
  void far_pairs(Discs& d, PairBlock& b) {
    for_each_block(list_.far_pairs().size(), [&](std::size_t first, std::size_t last) {
      respond_pairs<FlowPartner>(d, list_.far_pairs(), first, last, b);
      apply_block<FlowPartner>(d, list_.far_pairs(), first, b);
    });
  }

  // The bed pairs of discs [.., prepared) not yet done, in list order, in blocks cut where the
  // chunks of the pass end. So that the tallies do not depend on where that is, their loss
  // rates go into eight lanes by the pair's place in the whole list (lane q mod 8, each summed
  // in list order), and their largest overlap is kept at its first pair; add_bed_tally adds
  // them to the step's at one fixed place, after the far pairs.
  struct BedProgress {
    std::size_t next = 0;  // first bed pair not yet done
    double normal[8] = {}, tangential[8] = {};
    double max_overlap_ratio = 0;
    std::size_t overlap_i = 0, overlap_j = 0;
    std::size_t overlap_pair = 0;  // threads (thread_bed_pairs): the pair with the largest ratio
  };
  void bed_pairs_before(Discs& d, std::size_t prepared, PairBlock& b) {
    const std::vector<CandidatePair>& bed = list_.bed_pairs();
    BedProgress& g = bed_progress_;
    std::size_t end = g.next;
    while (end < bed.size() && bed[end].i < prepared) ++end;
    while (g.next < end) {
      const std::size_t first = g.next, last = bed_block_end(bed, first, end);
      respond_pairs<BedPartner>(d, bed, first, last, b);
      for (std::size_t q = first; q < last; ++q) {
        g.normal[q % 8] += b.power_normal[q - first];
        g.tangential[q % 8] += b.power_tangential[q - first];
      }
      if (b.max_at < b.count && b.max_overlap_ratio > g.max_overlap_ratio) {
        g.max_overlap_ratio = b.max_overlap_ratio;
        g.overlap_i = bed[first + b.max_at].i, g.overlap_j = d.size() + bed[first + b.max_at].j;
      }
      apply_block<BedPartner, false, false>(d, bed, first, b);
      g.next = last;
    }
  }
  // Where a block of bed pairs starting at `first` ends: kSize pairs on, or before, but never
  // between two pairs of one disc. apply_block sums a disc's run within a block before adding it,
  // so a disc's bed pairs must fall in one block wherever the blocks start (the pass's chunks,
  // the threads' ranges), or the sum would depend on them.
  static std::size_t bed_block_end(const std::vector<CandidatePair>& bed, std::size_t first, std::size_t end) {
    std::size_t last = std::min(end, first + PairBlock::kSize);
    if (last < end) {
      std::size_t boundary = last;
      while (boundary > first && bed[boundary].i == bed[boundary - 1].i) --boundary;
      if (boundary > first) last = boundary;  // else one disc fills the block: cut it anyway
    }
    return last;
  }
  void add_bed_tally() {
    const BedProgress& g = bed_progress_;
    tally_.power_normal += lane_sum(g.normal);
    tally_.power_tangential += lane_sum(g.tangential);
    if (g.max_overlap_ratio > tally_.max_overlap_ratio)
      tally_.max_overlap_ratio = g.max_overlap_ratio, tally_.overlap_i = g.overlap_i, tally_.overlap_j = g.overlap_j;
  }

  void refresh_list(const Discs& d) {
    if (list_.moved_too_far(d, setup_.length)) rebuild_list(d);
  }
  void rebuild_list(const Discs& d) {
    const ContactHistory kept = kept_history(d.size());
    list_.rebuild(d, bed_, setup_.length);
    note_materials(d);
    carry_history(kept, d.size());
  }

  // The stretches of the touching contacts, keyed by their discs, sorted by key.
  struct ContactHistory {
    std::vector<std::pair<std::uint64_t, double>> entries;
  };
  // Keys: (i, partner) with partner j < n a flow disc, n + k bed disc k, and 2^32 - 1 the wall.
  static constexpr std::uint64_t kWallPartner = 0xffffffffULL;
  static std::uint64_t pair_key(std::size_t i, std::size_t partner) {
    return (static_cast<std::uint64_t>(i) << 32) | static_cast<std::uint64_t>(partner);
  }
  static std::uint64_t wall_key(std::size_t i) { return (static_cast<std::uint64_t>(i) << 32) | kWallPartner; }
  static std::pair<std::size_t, double> split_key(std::uint64_t key) {
    const std::uint64_t partner = key & 0xffffffffULL;
    return {static_cast<std::size_t>(key >> 32), partner == kWallPartner ? -1.0 : static_cast<double>(partner)};
  }
  std::vector<double>& stretches_of(const std::vector<CandidatePair>& pairs) {
    std::vector<double>& s = &pairs == &list_.pairs() ? near_stretch_
                             : &pairs == &list_.far_pairs() ? far_stretch_ : bed_stretch_;
    if (s.size() != pairs.size()) s.assign(pairs.size(), 0.0);  // a list with no springs yet
    return s;
  }
  ContactHistory kept_history(std::size_t n) const {
    ContactHistory h;
    if constexpr (Law::has_history) {
      auto keep = [&](const std::vector<CandidatePair>& pairs, const std::vector<double>& s, std::size_t offset) {
        if (s.size() != pairs.size()) return;
        for (std::size_t q = 0; q < pairs.size(); ++q)
          if (s[q] != 0) h.entries.push_back({pair_key(pairs[q].i, offset + pairs[q].j), s[q]});
      };
      keep(list_.pairs(), near_stretch_, 0);
      keep(list_.far_pairs(), far_stretch_, 0);
      keep(list_.bed_pairs(), bed_stretch_, n);
      for (std::size_t i = 0; i < wall_stretch_.size(); ++i)
        if (wall_stretch_[i] != 0) h.entries.push_back({wall_key(i), wall_stretch_[i]});
      std::sort(h.entries.begin(), h.entries.end());
    } else {
      (void)n;
    }
    return h;
  }
  void carry_history(const ContactHistory& h, std::size_t n) {
    if constexpr (Law::has_history) {
      auto find = [&](std::uint64_t key) {
        const auto it = std::lower_bound(h.entries.begin(), h.entries.end(), std::pair<std::uint64_t, double>{key, -INFINITY});
        return it != h.entries.end() && it->first == key ? it->second : 0.0;
      };
      auto carry = [&](const std::vector<CandidatePair>& pairs, std::vector<double>& s, std::size_t offset) {
        s.assign(pairs.size(), 0.0);
        if (h.entries.empty()) return;
        for (std::size_t q = 0; q < pairs.size(); ++q) s[q] = find(pair_key(pairs[q].i, offset + pairs[q].j));
      };
      carry(list_.pairs(), near_stretch_, 0);
      carry(list_.far_pairs(), far_stretch_, 0);
      carry(list_.bed_pairs(), bed_stretch_, n);
      if (setup_.flat_wall) {
        wall_stretch_.assign(n, 0.0);
        for (std::size_t i = 0; i < n && !h.entries.empty(); ++i) wall_stretch_[i] = find(wall_key(i));
      }
    } else {
      (void)h, (void)n;
    }
  }
  // Whether every flow disc has one radius, one mass and one moment of inertia (the paper's
  // scenes): then the pair loop takes them as constants instead of gathering four values per
  // pair and dividing for eq. 7's M_eff, and the per-disc pass and the integrators' updates
  // neither read them nor divide by them per disc, which matters most at 10^6 discs, where the
  // pass streams the state from memory (docs/reports/performance.md, "what each effect costs").
  // The same arithmetic on the same values: the same bits as the general loops
  // (tests/physics/test_kernel_oracle.cpp). Materials are fixed during a run; checked again at
  // every neighbour-list build all the same, which costs one pass.
  void note_materials(const Discs& d) {
    const std::size_t n = d.size();
    bool same = uniform_allowed_ && n > 0;
    for (std::size_t i = 1; i < n && same; ++i)
      same = d.radius[i] == d.radius[0] && d.mass[i] == d.mass[0] && d.inertia[i] == d.inertia[0];
    uniform_ = same;
    uniform_radius_ = same ? d.radius[0] : 0.0;
    uniform_mass_ = same ? d.mass[0] : 0.0;
    uniform_inertia_ = same ? d.inertia[0] : 0.0;
  }

  double bed_effective_mass(double m_i) const {
    return setup_.bed_infinite_mass ? m_i : effective_mass(m_i, setup_.bed_mass);
  }
  void note_overlap(double overlap, double r, std::size_t i, std::size_t j) {
    if (!(overlap > tally_.max_overlap_ratio * r)) return;  // divides only for a new maximum
    tally_.max_overlap_ratio = overlap / r, tally_.overlap_i = i, tally_.overlap_j = j;
  }
  // One pass over the discs: prepare(i) (the integrator's update), gravity as the starting
  // force, the guard quantities of the state the evaluation sees, and the neighbour list's
  // displacement test. True when the list must be rebuilt. Written so that it vectorises with
  // prepare inlined: no branch, and only reductions the order of which cannot matter (integer
  // max and or); which disc holds an extreme is looked up only when a guard trips
  // (locate_extremes). Locals throughout: stores into the force arrays could alias the members
  // as far as the compiler knows.
  struct PassGuards {
    std::uint64_t max_speed_bits = 0;
    int non_finite = 0, below_bed = 0, moved_far = 0;
    void merge(const PassGuards& o) {
      max_speed_bits = std::max(max_speed_bits, o.max_speed_bits);
      non_finite |= o.non_finite, below_bed |= o.below_bed, moved_far |= o.moved_far;
    }
  };
  // Discs from which the pass prefetches every array it streams, kAheadDiscs discs ahead of
  // itself (StreamsAhead), where the state (about 360 B per disc for Gear) is far larger than
  // the caches and the pass is bound by memory: the hardware prefetcher does not run that far
  // ahead of a dozen streams at once. Prefetching from the pair loop instead slows the pair loop
  // by as much as it speeds the pass (docs/reports/performance.md).
  static constexpr std::size_t kPrefetchFrom = 100000;
  // The arrays one pass reads and writes, each with its bytes per disc, for a group's lines
  // kAheadDiscs discs ahead of the pass to be fetched while it works on the group.
  struct StreamsAhead {
    static constexpr std::size_t kAheadDiscs = 96;
    std::array<const char*, 32> first{};
    std::array<std::size_t, 32> bytes_per_disc{};
    std::size_t count = 0;
    void add(const void* array, std::size_t bytes) {
      if (count == first.size()) return;  // the rest left to the hardware prefetcher
      first[count] = static_cast<const char*>(array), bytes_per_disc[count++] = bytes;
    }
    [[gnu::always_inline]] void group_ahead_of(std::size_t disc) const {
      for (std::size_t k = 0; k < count; ++k) {
        const char* line = first[k] + (disc + kAheadDiscs) * bytes_per_disc[k];
        for (std::size_t b = 0; b < bytes_per_disc[k] * kLanes; b += 64) __builtin_prefetch(line + b, 1, 3);
      }
    }
  };
  // The pass with the discs' masses and radii as constants when they are (note_materials).
  // pairs_follow: on threads, each thread's pass is followed by its pairs (evaluate; the steps of
  // threaded_pairs' comment), as the serial pass is by `follow`.
  template <bool ResetTorque, class Prepare, class Follow>
  bool pass_over_discs(Discs& d, Prepare&& prepare, Follow&& follow,
                       std::span<const PreparedStream> prepare_streams = {}, bool pairs_follow = false) {
    if (uniform_)
      return begin_evaluation<ResetTorque>(d, prepare, follow, prepare_streams, pairs_follow,
                                           SharedByAll{uniform_mass_}, SharedByAll{uniform_radius_});
    return begin_evaluation<ResetTorque>(d, prepare, follow, prepare_streams, pairs_follow, PerDisc{d.mass.data()},
                                         PerDisc{d.radius.data()});
  }
  template <bool ResetTorque, class Prepare, class Follow, class Mass, class Radius>
  bool begin_evaluation(Discs& d, Prepare& prepare, Follow& follow, std::span<const PreparedStream> prepare_streams,
                        bool pairs_follow, Mass m,
                        Radius r) {
    constexpr bool kPerDiscMaterials = std::is_same_v<Mass, PerDisc>;
    tally_ = {};
    const std::size_t n = d.size();
    const DiscPointers p(d);
    double *x = p.x, *fx = p.fx, *fy = p.fy, *torque = p.torque;
    const double *y = p.y, *vx = p.vx, *vy = p.vy;
    std::int32_t* image = p.image;
    const bool has_origin = list_.origin_x().size() == n;
    const double* x0 = has_origin ? list_.origin_x().data() : x;
    const double* y0 = has_origin ? list_.origin_y().data() : y;
    const double gx = setup_.gravity_x, gy = setup_.gravity_y;
    const double length = setup_.length;
    const double move_limit_sq = 0.25 * list_.skin() * list_.skin();
    // Groups of kLanes discs when prepare's state is interleaved (DiscLane) or the pass
    // prefetches (a group's lines at a time); else one flat loop, which is faster than groups
    // while the discs fit in cache (Verlet at 4000 discs).
    constexpr bool kLaned = std::is_invocable_v<Prepare&, DiscLane>;
    const bool stream_ahead = n >= kPrefetchFrom;
    StreamsAhead ahead;
    if (stream_ahead) {
      for (const double* a : std::initializer_list<const double*>{p.x, p.y, p.vx, p.vy, p.fx, p.fy, x0, y0})
        ahead.add(a, sizeof(double));
      if constexpr (ResetTorque) ahead.add(p.omega, sizeof(double)), ahead.add(p.torque, sizeof(double));
      if constexpr (kPerDiscMaterials)
        for (const double* a : {p.mass, p.radius, p.inertia}) ahead.add(a, sizeof(double));
      ahead.add(p.image, sizeof(std::int32_t));
      for (const PreparedStream& s : prepare_streams) ahead.add(s.first, s.bytes_per_disc);
    }
    // One chunk of the pass, its guard quantities in local reductions (integer max and or, so
    // that chunks can merge in any order) merged into `into` at the end.
    auto scan = [&](std::size_t from, std::size_t end, PassGuards& into) {
      const std::size_t to = std::min(end, from + chunk_);
      std::uint64_t max_speed_bits = 0;  // speeds^2 >= 0 order as their bit patterns do
      int non_finite = 0, below_bed = 0, moved_far = 0, unwrapped = 0;
      auto disc = [&](DiscLane s) __attribute__((always_inline)) {
        const std::size_t i = s.i;
        if constexpr (kLaned)
          prepare(s);
        else
          prepare(i);
        unwrapped |= !wrap_once(x[i], image[i], length);
        fx[i] = m(i) * gx;
        fy[i] = m(i) * gy;
        if constexpr (ResetTorque) torque[i] = 0;
        non_finite |= !is_finite(x[i]) | !is_finite(y[i]) | !is_finite(vx[i]) | !is_finite(vy[i]);
        const double speed2 = (vx[i] * vx[i] + vy[i] * vy[i]) / (r(i) * r(i));
        max_speed_bits = std::max(max_speed_bits, std::bit_cast<std::uint64_t>(speed2));
        below_bed |= y[i] < 0;
        moved_far |= moved_beyond(x[i], y[i], x0[i], y0[i], length, move_limit_sq);
      };
      // The lanes of a group are one vector; a chunk's ends need not fall on a group's.
      auto groups = [&](auto prefetching) __attribute__((always_inline)) {
        std::size_t next = from;
        for (; next < to && next % kLanes != 0; ++next) disc(lane_of(next));
        for (; next + kLanes <= to; next += kLanes) {
          if constexpr (decltype(prefetching)::value) ahead.group_ahead_of(next);
          const std::size_t group = next / kLanes;
#pragma GCC ivdep  // every access is to disc i: no dependence between lanes
          for (std::size_t lane = 0; lane < kLanes; ++lane) disc({next + lane, group, lane});
        }
        for (; next < to; ++next) disc(lane_of(next));
      };
      if (stream_ahead) {
        groups(std::true_type{});
      } else if constexpr (kLaned) {
        groups(std::false_type{});
      } else {
#pragma GCC ivdep  // every access is to disc i: no dependence between iterations
        for (std::size_t i = from; i < to; ++i) disc({i, 0, 0});  // prepare takes i alone
      }
      if (unwrapped)  // moved a chute length or more in one step: already a guard trip
        for (std::size_t i = from; i < to; ++i) wrap_periodic(x[i], image[i], length);
      into.merge({max_speed_bits, non_finite, below_bed, moved_far});
      return to;
    };
    PassGuards all{0, 0, 0, !has_origin};
    if (threaded(d)) {  // each thread its share, its own pairs following; the others after the pass
      busy_seconds_.assign(static_cast<std::size_t>(threads_), 0.0);
#pragma omp parallel num_threads(threads_)
      {
        double start = omp_get_wtime();
        const auto team = static_cast<std::size_t>(omp_get_num_threads());
        const auto me = static_cast<std::size_t>(omp_get_thread_num());
        PassGuards mine;
        if (pairs_follow && has_origin && plans_.size() == team) {  // the steps of threaded_pairs' comment
          ThreadPlan& p = plans_[me];
          for (std::size_t from = p.own_from; from < p.zone_to;) from = scan(from, p.zone_to, mine);
          for (std::size_t from = p.zone_from; from < p.own_to;) from = scan(from, p.own_to, mine);
          zone_bed_pairs(d, me);
          busy_seconds_[me] += omp_get_wtime() - start;  // the waits and the shared kept blocks not counted
#pragma omp barrier
          compute_kept_blocks(d);
#pragma omp single nowait
          kept_computed_ = true;
          start = omp_get_wtime();
          add_kept(d, me, p.from_block, p.early_from);
          p.leading_done = true;
          for (std::size_t from = p.zone_to; from < p.zone_from;) {
            from = scan(from, p.zone_from, mine);
            follow_own(d, me, from);
          }
          follow_own(d, me, p.own_to);
          add_kept(d, me, p.early_to, p.to_block);
          p.trailing_done = true;
          busy_seconds_[me] += omp_get_wtime() - start;
#pragma omp critical(chute_pass_guards)
          all.merge(mine);
#pragma omp barrier
          if (!all.moved_far) finish_threaded_pairs(d, me, team);  // else the list is rebuilt, the pairs start over
        } else {
          for (std::size_t from = share_start(me, team, n), end = share_start(me + 1, team, n); from < end;)
            from = scan(from, end, mine);
#pragma omp critical(chute_pass_guards)
          all.merge(mine);
          busy_seconds_[me] += omp_get_wtime() - start;
        }
      }
    } else {  // in order, the pair loop following (no parallel region: it costs even alone)
      for (std::size_t from = 0; from < n;) {
        from = scan(from, n, all);
        if (!all.moved_far) follow(from);  // a stale list's pairs would only be dropped
      }
    }
    const std::uint64_t max_speed_bits = all.max_speed_bits;
    const int non_finite = all.non_finite, below_bed = all.below_bed, moved_far = all.moved_far;
    tally_.finite = !non_finite;
    tally_.max_speed_per_radius_sq = std::bit_cast<double>(max_speed_bits);
    tally_.lowest_height = below_bed ? -1.0 : 0.0;  // the sign; locate_extremes gives the value
    return moved_far;
  }

  // Back to gravity alone and no contact tallies, keeping the guard quantities of the pass.
  void restart_forces(Discs& d) {
    for (std::size_t i = 0; i < d.size(); ++i) {
      d.fx[i] = d.mass[i] * setup_.gravity_x;
      d.fy[i] = d.mass[i] * setup_.gravity_y;
      if constexpr (Law::uses_rotation) d.torque[i] = 0;
    }
    tally_.power_normal = tally_.power_tangential = 0;
    tally_.max_overlap_ratio = 0;
    tally_.overlap_i = tally_.overlap_j = 0;
  }

 public:
  // Which discs hold the fastest speed per radius and the lowest height at the state the last
  // evaluation saw (call it before the state changes), for a guard's report.
  void locate_extremes(const Discs& d) {
    double max_speed2 = -1, lowest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < d.size(); ++i) {
      const double speed2 = (d.vx[i] * d.vx[i] + d.vy[i] * d.vy[i]) / (d.radius[i] * d.radius[i]);
      if (speed2 > max_speed2) max_speed2 = speed2, tally_.fastest = i;
      if (d.y[i] < lowest) lowest = d.y[i], tally_.lowest = i;
    }
    tally_.lowest_height = lowest;
  }

 private:
  // Finite: neither infinite nor NaN, from the exponent bits (a test that vectorises).
  [[gnu::always_inline]] static bool is_finite(double v) {
    return (std::bit_cast<std::uint64_t>(v) & 0x7ff0000000000000ULL) != 0x7ff0000000000000ULL;
  }

  Law law_;
  Law bed_law_;  // bed_law_of(law_)
  BedDiscs bed_;
  ForceSetup setup_;
  NeighbourList list_;
  ForceTally tally_;
  PairBlock serial_block_;
  // Threads (threaded_pairs): the kept blocks, each thread's own block, the near blocks'
  // tallies, the bed pairs' loss rates and each thread's largest bed overlap.
  std::vector<PairBlock> blocks_, thread_blocks_;
  std::vector<std::size_t> slot_of_, kept_blocks_;
  std::vector<BlockTally> near_tally_;
  std::vector<double> bed_power_normal_, bed_power_tangential_;
  std::vector<BedProgress> bed_maxima_;
  BedProgress bed_progress_;
  std::vector<double> near_stretch_, far_stretch_, bed_stretch_, wall_stretch_;  // laws with history
  bool uniform_allowed_ = true, uniform_ = false;
  double uniform_radius_ = 0, uniform_mass_ = 0, uniform_inertia_ = 0;
  std::size_t chunk_ = 2048;  // one per block in flight (threads: a batch)
  int threads_ = 1;
  std::size_t threaded_from_ = kThreadedFromDiscs;
  std::vector<double> share_weight_;  // set_thread_shares, rebalance_threads; empty: equal shares
  std::vector<ThreadPlan> plans_;     // plan_threads
  bool kept_computed_ = false;        // this step's kept blocks (plan_threads)
  bool pairs_done_ = false;           // this step's pairs and tallies, by the threads of the pass
  bool fixed_shares_ = false;
  std::vector<double> busy_seconds_;   // per thread, in the step being made
  std::vector<double> force_vx_, force_vy_, force_omega_;  // predicted_velocity_arrays
  bool read_predicted_ = false;
};

}  // namespace chute
