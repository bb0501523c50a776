// Specialisation can never change the physics: every specialised kernel (a law whose missing
// effects are compiled out) follows the same trajectory as a general kernel that always has
// rotation and decides each effect at run time, on a short run of a dense frictional flow. The
// pair loop for discs of one radius and mass gives the same bits as the one for any discs.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "run/engine.hpp"

#include "setup/bed.hpp"
#include "kernel/chute_forces.hpp"
#include "core/contact_law.hpp"
#include "core/normal_collision.hpp"
#include "setup/initial_state.hpp"
#include "kernel/integrators.hpp"
#include "kernel/split_damping.hpp"
#include "core/scene.hpp"

using namespace chute;

namespace {

// The general law: every term present, each switched by a run-time flag, rotation and the
// tangential springs' history always on.
struct GeneralNormal {
  NormalFamily family = NormalFamily::hertz;
  double k_N = 0, damping = 0;  // damping: gamma_N, or alpha for hertz_tsuji
  bool clamp = false;
  double opening_share = 1.0;
  bool damps() const { return damping != 0; }
  std::string name() const { return "general"; }
  double elastic_force(double overlap) const {
    return family == NormalFamily::linear ? k_N * overlap : hertz_elastic_force(k_N, overlap);
  }
  double elastic_energy(double overlap) const {
    return family == NormalFamily::linear ? 0.5 * k_N * overlap * overlap : hertz_elastic_energy(k_N, overlap);
  }
  double damping_rate(double m_eff, double overlap) const {  // the coefficient of dxi/dt
    return family == NormalFamily::hertz_tsuji ? damping * std::sqrt(m_eff * k_N) * std::sqrt(std::sqrt(overlap))
                                               : damping * m_eff;
  }
  double force(double m_eff, double overlap, double overlap_rate) const {
    const double f = family == NormalFamily::hertz_tsuji
                         ? tsuji_hertz_normal_force(k_N, damping, m_eff, overlap, overlap_rate)
                         : elastic_force(overlap) + damping * m_eff * overlap_rate;
    return clamp ? (f > 0 ? f : 0.0) : f;
  }
};

enum class Tangential { none, haff_werner, cundall_strack };

struct GeneralFriction {
  double gamma_S = 0, mu = 0, k_T = 0, gamma_T = 0, dt = 0, inv_dt = 0;
  Tangential kind = Tangential::haff_werner;
  static constexpr bool has_tangential = true;
  static constexpr bool has_history = true;
  bool active() const { return kind != Tangential::none; }
  static const char* name() { return "general"; }
  TangentialSpring force(double m_eff, double slip, double normal_force, double stretch) const {
    if (kind == Tangential::cundall_strack)
      return cundall_strack_force(k_T, gamma_T, mu, dt, inv_dt, m_eff, slip, normal_force, stretch);
    if (kind == Tangential::haff_werner) {
      const double f = haff_werner_tangential_force(gamma_S, mu, m_eff, slip, normal_force);
      return {f, 0.0, -f * slip};
    }
    return {0.0, 0.0, 0.0};
  }
  double spring_energy(double stretch) const { return 0.5 * k_T * stretch * stretch; }
  double slip_decay(double m_eff, double inv_k, double h) const { return std::exp(-gamma_S * m_eff * inv_k * h); }
  double slip_impulse_with(double decay, double w0, double inv_k, double normal_impulse) const {
    const double q = (w0 * decay - w0) / inv_k;
    return std::clamp(q, -mu * std::abs(normal_impulse), mu * std::abs(normal_impulse));
  }
};

struct GeneralRolling {
  double mu_R = 0, eta_R = 0, inv_dt = 0;
  bool on = false;
  static constexpr bool active = true;
  static const char* name() { return "general"; }
  double torque(double spin, double normal_force, double rolling_radius, double rolling_inertia) const {
    return on ? rolling_resistance_torque(mu_R, eta_R, inv_dt, spin, normal_force, rolling_radius, rolling_inertia) : 0.0;
  }
};

using GeneralLaw = ContactLaw<GeneralNormal, GeneralFriction, GeneralRolling>;

struct Effects {
  bool damping, clamp;
  Tangential friction = Tangential::none;
  bool rolling = false;
  NormalFamily family = NormalFamily::hertz;
};

Scene oracle_scene(const Effects& e) {
  Scene s;
  s.particles.count = 120;
  s.chute.length_R = 20;
  s.bed.type = BedType::rough;
  s.effects.normal_damping = e.damping;
  s.effects.clamp_normal_force = e.clamp;
  s.effects.friction = e.friction == Tangential::cundall_strack ? FrictionLaw::cundall_strack
                       : e.friction == Tangential::haff_werner  ? FrictionLaw::haff_werner
                                                                : FrictionLaw::none;
  s.initial.spacing_R = 1.97;  // overlapping: every neighbour pair in contact from the first step
  s.initial.disturbance_R = 0.02;
  return s;
}

ForceSetup setup_of(const Scene& s, const Chute& chute) {
  const double alpha = s.chute.angle_deg * M_PI / 180.0;
  ForceSetup setup;
  setup.gravity_x = -s.chute.gravity * std::sin(alpha);
  setup.gravity_y = -s.chute.gravity * std::cos(alpha);
  setup.length = chute.length;
  setup.cell_size = 2.0 * s.particles.radius;
  setup.bed_mass = s.particles.mass;
  return setup;
}

// A state with the discs already moving into each other and spinning, so every term acts from
// the first step.
Discs moving_start(const Scene& s, double length) {
  Discs d = initial_discs(s, length);
  // The lowest row lowered into the bed discs (centres 1.5 R above theirs), so that bed
  // contacts act from the first step too.
  const double lowest = *std::min_element(d.y.begin(), d.y.end());
  for (double& y : d.y) y -= lowest - 1.5 * s.particles.radius;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1, 1);
  for (std::size_t i = 0; i < d.size(); ++i) {
    d.vx[i] = 3 * u(rng);
    d.vy[i] = -2 + 2 * u(rng);
    d.omega[i] = 0.3 * u(rng);
  }
  return d;
}

// Swaps a few discs with ones far down the list, so that some neighbours' indices lie far apart.
void scramble(Discs& d) {
  for (std::size_t k = 0; k < 12; ++k) {
    const std::size_t a = 7 + 29 * k, b = d.size() - 1 - 31 * k;
    for (auto member : {&Discs::x, &Discs::y, &Discs::vx, &Discs::vy, &Discs::omega}) std::swap((d.*member)[a], (d.*member)[b]);
  }
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

template <class Law, template <bool> class Integrator, class Configure, class... Args>
Discs run_with(const Law& law, const Scene& s, long steps, bool scrambled, Configure&& configure, Args... args) {
  const Chute chute = build_chute(s);
  ForcesFor<Law, Integrator<Law::uses_rotation>> forces(law, chute.bed, setup_of(s, chute));
  configure(forces);
  Integrator<Law::uses_rotation> integrator(args...);
  Discs d = moving_start(s, chute.length);
  if (scrambled) scramble(d);
  if constexpr (!Law::uses_rotation)
    for (double& w : d.omega) w = 0;  // a frictionless kernel has no angular state at all
  const double dt = s.integration.dt;
  forces.set_stepping(0.0);  // as the engine's kernels start (run/kernel_product.hpp)
  integrator.start(d, forces, dt);
  forces.set_stepping(dt);
  for (long k = 0; k < steps; ++k) integrator.step(d, forces, dt, chute.length);
  configure(forces);  // called again after the run: it can look at the forces' state
  return d;
}

template <class Law, template <bool> class Integrator, class... Args>
Discs run(const Law& law, const Scene& s, long steps, Args... args) {
  return run_with<Law, Integrator>(law, s, steps, false, [](ForcesFor<Law, Integrator<Law::uses_rotation>>&) {}, args...);
}

template <class Law, template <bool> class Integrator, class... Args>
void compare(const Effects& e, const Law& law, const GeneralLaw& general, double dt, Args... args) {
  Scene s = oracle_scene(e);
  s.integration.dt = dt;
  const long steps = 400;
  bool uniform = false, general_discs = true;
  double overlap = 0;
  const Discs special = run_with<Law, Integrator>(law, s, steps, false, [&](ForcesFor<Law, Integrator<Law::uses_rotation>>& f) {
    uniform = f.uniform_discs();
    overlap = f.tally().max_overlap_ratio;
  }, args...);
  CHECK(overlap > 0.01);  // the discs were in contact at the end
  // The loops that read every disc's radius, mass and moment of inertia (the pair loop, the
  // per-disc pass, the integrator's update): the same bits as the ones that take them as the
  // constants they are here.
  const Discs gathered = run_with<Law, Integrator>(law, s, steps, false, [&](ForcesFor<Law, Integrator<Law::uses_rotation>>& f) {
    f.set_uniform_kernel(false);
    general_discs = !f.uniform_discs();
  }, args...);
  CHECK(uniform);
  CHECK(general_discs);
  for (auto member : {&Discs::x, &Discs::y, &Discs::vx, &Discs::vy, &Discs::omega})
    CHECK(same_bits(special.*member, gathered.*member));
  Discs reference = run<GeneralLaw, Integrator>(general, s, steps, args...);
  if (e.friction == Tangential::none)
    for (double& w : reference.omega) w = 0;  // the general kernel kept the (untouched) start spin
  double worst = 0, moved = 0;
  for (std::size_t i = 0; i < special.size(); ++i) {
    for (double diff : {special.x[i] - reference.x[i], special.y[i] - reference.y[i], special.vx[i] - reference.vx[i],
                        special.vy[i] - reference.vy[i], special.omega[i] - reference.omega[i]})
      worst = std::max(worst, std::abs(diff));
    CHECK(special.image[i] == reference.image[i]);
    moved = std::max(moved, std::abs(special.vy[i] - (-2.0)));
  }
  INFO(law.name() << " damping " << e.damping << " clamp " << e.clamp << " dt " << dt);
  CHECK(worst <= 1e-9);
  CHECK(moved > 0.1);  // the run did something
}

// Every law the engine builds (run/kernel_product.hpp) against the general one: each normal
// family elastic, damped and clamped, with each tangential part, with and without rolling
// resistance. The split method relaxes only laws without history and rolling.
template <template <bool> class Integrator, class... Args>
void compare_all_laws(double dt, Args... args) {
  constexpr bool kSplit = requires { Integrator<true>::relaxes_contacts; };
  const Scene p;
  // Stiffnesses that press the overlapping start about as hard as the paper's Hertz constants.
  struct Family {
    NormalFamily family;
    double k_N, damping;
  };
  for (const Family& fam : {Family{NormalFamily::hertz, p.contact.k_N, p.contact.gamma_N},
                            Family{NormalFamily::linear, 50.0, 300.0}, Family{NormalFamily::hertz_tsuji, p.contact.k_N, 0.6}}) {
    for (const auto& [damping, clamp] : {std::pair{false, false}, std::pair{true, false}, std::pair{true, true}}) {
      const double strength = damping ? fam.damping : 0.0;
      const GeneralNormal general_normal{fam.family, fam.k_N, strength, clamp};
      auto with_normal = [&](auto normal) {
        using Normal = decltype(normal);
        const HaffWernerFriction hw{p.contact.gamma_S, p.contact.mu};
        const CundallStrackFriction cs{40.0, 5.0, p.contact.mu, dt, 1.0 / dt};
        const RollingResistance rr{0.05, 20.0, 1.0 / dt};
        const GeneralFriction g_none{p.contact.gamma_S, p.contact.mu, 40.0, 5.0, dt, 1.0 / dt, Tangential::none};
        GeneralFriction g_hw = g_none, g_cs = g_none;
        g_hw.kind = Tangential::haff_werner, g_cs.kind = Tangential::cundall_strack;
        const GeneralRolling off{}, on{0.05, 20.0, 1.0 / dt, true};
        const Effects e{damping, clamp, Tangential::none, false, fam.family};
        Effects e_hw = e, e_cs = e;
        e_hw.friction = Tangential::haff_werner, e_cs.friction = Tangential::cundall_strack;
        compare<ContactLaw<Normal, NoFriction>, Integrator>(e, {normal, {}}, {general_normal, g_none, off}, dt, args...);
        compare<ContactLaw<Normal, HaffWernerFriction>, Integrator>(e_hw, {normal, hw}, {general_normal, g_hw, off}, dt,
                                                                    args...);
        if constexpr (!kSplit) {
          compare<ContactLaw<Normal, HaffWernerFriction, RollingResistance>, Integrator>(
              e_hw, {normal, hw, rr}, {general_normal, g_hw, on}, dt, args...);
          compare<ContactLaw<Normal, CundallStrackFriction>, Integrator>(e_cs, {normal, cs}, {general_normal, g_cs, off},
                                                                         dt, args...);
          compare<ContactLaw<Normal, CundallStrackFriction, RollingResistance>, Integrator>(
              e_cs, {normal, cs, rr}, {general_normal, g_cs, on}, dt, args...);
        }
      };
      switch (fam.family) {
        case NormalFamily::hertz:
          with_normal(HertzNormal{fam.k_N, strength, clamp});
          break;
        case NormalFamily::linear:
          with_normal(LinearNormal{fam.k_N, strength, clamp});
          break;
        case NormalFamily::hertz_tsuji:
          with_normal(TsujiHertzNormal{fam.k_N, strength, clamp});
          break;
      }
    }
  }
}

}  // namespace

TEST_CASE("every specialised Gear kernel follows the general kernel", "[oracle]") {
  compare_all_laws<GearPredictorCorrector>(2e-5, 3.0 / 16.0);
}

TEST_CASE("every specialised velocity Verlet kernel follows the general kernel", "[oracle]") {
  compare_all_laws<VelocityVerlet>(2e-4);
}

TEST_CASE("every specialised split-damping kernel follows the general kernel", "[oracle]") {
  compare_all_laws<VerletExactDamping>(1e-3);
}

namespace {

// The pair loop trails the pass over the discs chunk by chunk (ChuteForces::evaluate). A row
// of the lattice holds about 25 discs, so with pairs more than 40 indices apart sent to the far
// list, neighbours in a row and in the next row are near (the loop trails the pass by about 25
// discs) and those of a few scrambled discs far. Chunks of 12 discs against one chunk of all
// discs: the same bits (12, so that chunk ends also cut Gear's groups of 8 discs, discs.hpp). Against the default split (no far pairs at this size): the same
// physics to round-off.
template <template <bool> class Integrator, class... Args>
void compare_chunkings(double dt, Args... args) {
  using Law = ContactLaw<HertzNormal, HaffWernerFriction>;
  Scene s = oracle_scene({true, false, Tangential::haff_werner});
  s.particles.count = 400;
  s.chute.length_R = 50;
  s.integration.dt = dt;
  const Law law{{s.contact.k_N, s.contact.gamma_N, false}, {s.contact.gamma_S, s.contact.mu}};
  const long steps = 3000;  // long enough for the rows to press into each other
  std::size_t far = 0;
  double overlap = 0;
  ForceTally chunked_tally, whole_tally;
  const Discs chunked = run_with<Law, Integrator>(law, s, steps, true, [&](ForcesFor<Law, Integrator<Law::uses_rotation>>& f) {
    if (f.neighbour_builds() == 0) f.set_chunking(12, 40);
    far = f.far_pairs();
    overlap = f.tally().max_overlap_ratio;
    chunked_tally = f.tally();
  }, args...);
  const Discs whole = run_with<Law, Integrator>(law, s, steps, true, [&](ForcesFor<Law, Integrator<Law::uses_rotation>>& f) {
    if (f.neighbour_builds() == 0) f.set_chunking(400, 40);
    whole_tally = f.tally();
  }, args...);
  // The loss rates and the largest overlap too (the energy ledger integrates the former).
  CHECK(std::memcmp(&chunked_tally.power_normal, &whole_tally.power_normal, sizeof(double)) == 0);
  CHECK(std::memcmp(&chunked_tally.power_tangential, &whole_tally.power_tangential, sizeof(double)) == 0);
  CHECK(chunked_tally.max_overlap_ratio == whole_tally.max_overlap_ratio);
  CHECK(chunked_tally.overlap_i == whole_tally.overlap_i);
  CHECK(chunked_tally.overlap_j == whole_tally.overlap_j);
  // Eight threads, each adding the responses to its own range of 50 discs: pairs reach up to
  // about 40 discs back across every range boundary, and the boundaries fall at all places
  // relative to the blocks of 256 pairs.
  const Discs threaded = run_with<Law, Integrator>(law, s, steps, true, [](ForcesFor<Law, Integrator<Law::uses_rotation>>& f) {
    if (f.neighbour_builds() == 0) f.set_chunking(400, 40), f.set_threads(8, 0);
  }, args...);
  const Discs plain = run_with<Law, Integrator>(law, s, steps, true, [](ForcesFor<Law, Integrator<Law::uses_rotation>>&) {}, args...);
  CHECK(far > 0);
  for (auto member : {&Discs::x, &Discs::y, &Discs::vx, &Discs::vy, &Discs::omega})
    CHECK(same_bits(threaded.*member, whole.*member));
  CHECK(overlap > 0);  // discs were in contact at the end
  for (auto member : {&Discs::x, &Discs::y, &Discs::vx, &Discs::vy, &Discs::omega})
    CHECK(same_bits(chunked.*member, whole.*member));
  double worst = 0;
  for (std::size_t i = 0; i < plain.size(); ++i)
    worst = std::max({worst, std::abs(plain.x[i] - chunked.x[i]), std::abs(plain.vx[i] - chunked.vx[i])});
  CHECK(worst <= 1e-9);
}
}  // namespace

TEST_CASE("one force evaluation's forces and tallies do not depend on the chunks", "[oracle]") {
  // The start: the lowest row pressed into the bed, every pair moving, so that the bed pairs'
  // blocks are cut at many chunk ends and every lane of their loss rates holds several values.
  // With the rows apart (pitch 2.5 R), the bed pairs alone make the tallies. On the long chute
  // the bed pairs fill several blocks of 256.
  using Law = ContactLaw<HertzNormal, HaffWernerFriction>;
  const double pitch = GENERATE(1.97, 2.5);
  const auto [count, length_R] = GENERATE(std::pair<long, double>{400, 50}, std::pair<long, double>{4000, 500});
  Scene s = oracle_scene({true, false, Tangential::haff_werner});
  s.particles.count = count;
  s.chute.length_R = length_R;
  s.initial.spacing_R = pitch;
  const Chute chute = build_chute(s);
  const Law law{{s.contact.k_N, s.contact.gamma_N, false}, {s.contact.gamma_S, s.contact.mu}};
  auto evaluate = [&](std::size_t chunk, int threads, std::vector<double> shares = {}) {
    ChuteForces<Law> forces(law, chute.bed, setup_of(s, chute));
    forces.set_chunking(chunk, 40);
    forces.set_threads(threads, 0);
    if (!shares.empty()) forces.set_thread_shares(shares);
    Discs d = moving_start(s, chute.length);
    scramble(d);
    forces(d);  // builds the neighbour list, then computes every pair after the pass
    forces(d);  // at the same positions: the pairs now follow the pass chunk by chunk
    return std::make_pair(d, forces.tally());
  };
  const auto [whole, whole_tally] = evaluate(static_cast<std::size_t>(count), 1);
  for (auto [chunk, threads] : {std::pair<std::size_t, int>{8, 1}, {3, 1}, {8, 3}, {2048, 1}, {2048, 2}}) {
    const auto [cut, cut_tally] = evaluate(chunk, threads);
    INFO("discs " << count << ", pitch " << pitch << ", chunk " << chunk << ", threads " << threads);
    for (auto member : {&Discs::fx, &Discs::fy, &Discs::torque}) CHECK(same_bits(cut.*member, whole.*member));
    CHECK(std::memcmp(&cut_tally.power_normal, &whole_tally.power_normal, sizeof(double)) == 0);
    CHECK(std::memcmp(&cut_tally.power_tangential, &whole_tally.power_tangential, sizeof(double)) == 0);
    CHECK(cut_tally.max_overlap_ratio == whole_tally.max_overlap_ratio);
    CHECK(cut_tally.overlap_i == whole_tally.overlap_i);
    CHECK(cut_tally.overlap_j == whole_tally.overlap_j);
  }
  // Unequal shares of the discs, as rebalancing the threads gives: boundaries anywhere.
  for (const std::vector<double>& shares : {std::vector<double>{0.9, 0.1}, {0.1, 0.9}, {0.05, 0.9, 0.05}}) {
    const auto [cut, cut_tally] = evaluate(2048, static_cast<int>(shares.size()), shares);
    INFO("discs " << count << ", pitch " << pitch << ", shares " << shares.size() << " from " << shares.front());
    for (auto member : {&Discs::fx, &Discs::fy, &Discs::torque}) CHECK(same_bits(cut.*member, whole.*member));
    CHECK(std::memcmp(&cut_tally.power_normal, &whole_tally.power_normal, sizeof(double)) == 0);
    CHECK(std::memcmp(&cut_tally.power_tangential, &whole_tally.power_tangential, sizeof(double)) == 0);
    CHECK(cut_tally.overlap_i == whole_tally.overlap_i);
  }
  CHECK(whole_tally.power_normal > 0);
}

TEST_CASE("the pair loop's chunks and threads change no bit and far pairs no physics", "[oracle]") {
  compare_chunkings<VelocityVerlet>(2e-4);
  compare_chunkings<GearPredictorCorrector>(5e-5, 3.0 / 16.0);
}

TEST_CASE("pair-force threads: 1 and 2 threads give byte-identical states and energies", "[threads]") {
  // Discs thrown into each other over the rough bed, so contacts span many cells from the start;
  // with the resolved contact onset too (pairs about to touch, velocity Verlet's predicted
  // velocities read by both threads).
  for (auto [kind, onset] : {std::pair{IntegratorKind::gear_3_16, ContactOnset::sampled},
                             std::pair{IntegratorKind::velocity_verlet, ContactOnset::sampled},
                             std::pair{IntegratorKind::gear_3_16, ContactOnset::resolved},
                             std::pair{IntegratorKind::velocity_verlet, ContactOnset::resolved}}) {
    INFO(to_string(kind) << ", contact_onset " << to_string(onset));
    Scene s = oracle_scene({true, false, Tangential::haff_werner});
    s.particles.count = 400;
    s.chute.length_R = 50;
    s.integration.integrator = kind;
    s.integration.contact_onset = onset;
    s.integration.dt = kind == IntegratorKind::gear_3_16 ? 5e-5 : 2e-4;
    const Chute chute = build_chute(s);
    Engine one(s, chute, moving_start(s, chute.length)), two(s, chute, moving_start(s, chute.length));
    two.set_threads(2, 0);  // the threaded loops on 400 discs
    REQUIRE(two.threads() == 2);
    const long steps = 1500;
    for (long done = 0; done < steps; done += 300) {
      one.advance(300);
      two.advance(300);
      const Discs &a = one.discs(), &b = two.discs();
      REQUIRE(same_bits(a.x, b.x));
      REQUIRE(same_bits(a.y, b.y));
      REQUIRE(same_bits(a.vx, b.vx));
      REQUIRE(same_bits(a.vy, b.vy));
      REQUIRE(same_bits(a.omega, b.omega));
      const EnergySample ea = one.energy(), eb = two.energy();
      REQUIRE(std::memcmp(&ea, &eb, sizeof ea) == 0);
    }
    CHECK(one.max_overlap_ratio() > 0);  // there were contacts
  }
}

namespace {
// Discs of unequal radii and masses pressed into each other over the rough bed: many touching
// pairs in several blocks of the pair loop, flow and bed partners, ratios that differ by radius.
template <class Law>
Discs squeezed_polydisperse(const Scene& s, double length) {
  Discs d = moving_start(s, length);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (std::size_t i = 0; i < d.size(); ++i) {
    d.radius[i] = s.particles.radius * (u(rng) < 0.5 ? 0.8 : 1.45);  // two sizes on a 2.05 R lattice
    d.mass[i] = s.particles.mass * d.radius[i] * d.radius[i] / (s.particles.radius * s.particles.radius);
    d.inertia[i] = 0.5 * d.mass[i] * d.radius[i] * d.radius[i];
    d.y[i] -= 0.08 * s.particles.radius * std::floor(d.y[i] / (2.05 * s.particles.radius));  // rows closer
  }
  // Two small discs half into each other: the largest overlap ratio, though not the deepest
  // overlap (the large discs press deeper), so a search by overlap alone would miss it.
  for (std::size_t k : {150, 151}) {
    d.radius[k] = 0.8 * s.particles.radius;
    d.mass[k] = 0.64 * s.particles.mass;
    d.inertia[k] = 0.5 * d.mass[k] * d.radius[k] * d.radius[k];
  }
  d.x[151] = d.x[150] + 0.8 * s.particles.radius, d.y[151] = d.y[150];
  if (d.x[151] >= length) d.x[151] -= length;
  return d;
}
}  // namespace

TEST_CASE("a step's tallies equal a brute-force pass over all pairs", "[oracle]") {
  using Law = ContactLaw<HertzNormal, HaffWernerFriction>;
  Scene s = oracle_scene({true, false, Tangential::haff_werner});
  s.particles.count = 400;
  s.chute.length_R = 50;
  const Chute chute = build_chute(s);
  const Law law{{s.contact.k_N, s.contact.gamma_N, false}, {s.contact.gamma_S, s.contact.mu}};
  ForceSetup setup = setup_of(s, chute);
  setup.cell_size = 3.0 * s.particles.radius;
  ChuteForces<Law> forces(law, chute.bed, setup);
  Discs d = squeezed_polydisperse<Law>(s, chute.length);
  forces(d);
  CHECK_FALSE(forces.uniform_discs());  // the general pair loop ran
  const ForceTally& t = forces.tally();

  // The oracle: every flow pair and every flow-bed pair, minimum image along x.
  const std::size_t n = d.size();
  double best = 0, deepest = 0, power_normal = 0, power_tangential = 0;
  std::size_t best_i = 0, best_j = 0, deepest_i = 0, touching = 0;
  auto visit = [&](std::size_t i, std::size_t j_id, double xj, double yj, double rj, double vxj, double vyj,
                   double wj, double m_eff) {
    const double dx = minimum_image(d.x[i] - xj, chute.length), dy = d.y[i] - yj;
    const double dist = std::sqrt(dx * dx + dy * dy), overlap = d.radius[i] + rj - dist;
    if (overlap <= 0) return;
    ++touching;
    const double ratio = overlap / std::min(d.radius[i], rj);
    if (ratio > best) best = ratio, best_i = i, best_j = j_id;
    if (overlap > deepest) deepest = overlap, deepest_i = i;
    const ContactKinematics c{dx / dist, dy / dist, overlap, d.vx[i] - vxj, d.vy[i] - vyj, d.omega[i], wj,
                              d.radius[i] - 0.5 * overlap, rj - 0.5 * overlap, m_eff};
    const ContactResponse r = law.respond(c);
    power_normal += r.power_normal;
    power_tangential += r.power_tangential;
  };
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j)
      visit(i, j, d.x[j], d.y[j], d.radius[j], d.vx[j], d.vy[j], d.omega[j], effective_mass(d.mass[i], d.mass[j]));
    for (std::size_t k = 0; k < chute.bed.size(); ++k)
      visit(i, n + k, chute.bed.x[k], chute.bed.y[k], chute.bed.radius[k], 0, 0, 0,
            effective_mass(d.mass[i], setup.bed_mass));
  }
  INFO("touching pairs " << touching << " best " << best << " at " << best_i << "," << best_j << " deepest " << deepest << " at " << deepest_i);
  REQUIRE(touching > 600);  // several blocks of 256 candidates
  REQUIRE(deepest_i != best_i);  // the largest ratio is not at the deepest overlap
  CHECK(t.max_overlap_ratio == Approx(best).epsilon(1e-12));
  CHECK(std::min(t.overlap_i, t.overlap_j) == std::min(best_i, best_j));
  CHECK(std::max(t.overlap_i, t.overlap_j) == std::max(best_i, best_j));
  CHECK(t.power_normal == Approx(power_normal).epsilon(1e-12));
  CHECK(t.power_tangential == Approx(power_tangential).epsilon(1e-12));
  CHECK(power_normal != 0);
}

TEST_CASE("the uniform-disc loops run only when every disc has one radius and one mass and one moment of inertia", "[oracle]") {
  using Law = ContactLaw<HertzNormal, HaffWernerFriction>;
  const Scene s = oracle_scene({true, false, Tangential::haff_werner});
  const Chute chute = build_chute(s);
  const Law law{{s.contact.k_N, s.contact.gamma_N, false}, {s.contact.gamma_S, s.contact.mu}};
  auto uniform_after = [&](auto change) {
    ChuteForces<Law> forces(law, chute.bed, setup_of(s, chute));
    Discs d = moving_start(s, chute.length);
    change(d);
    forces(d);
    return forces.uniform_discs();
  };
  CHECK(uniform_after([](Discs&) {}));
  CHECK_FALSE(uniform_after([](Discs& d) { d.mass[d.size() - 1] *= 1.0 + 1e-12; }));
  CHECK_FALSE(uniform_after([](Discs& d) { d.radius[0] *= 1.0 - 1e-12; }));
  CHECK_FALSE(uniform_after([](Discs& d) { d.inertia[d.size() / 2] *= 1.0 + 1e-12; }));
}
