#pragma once
// The resolved scene: every value a run needs, defaults filled in, validated.
// Plain data, no yaml-cpp here: scene_loader.cpp is the only place that parses YAML.
// Units are SI throughout (m, kg, s, rad internally; the angle is stored as given, in degrees).

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace chute {

enum class BedType { smooth, rough, flat, none };
// Effective mass of a contact between a flowing disc and a fixed bed disc / the flat wall.
// same_as_flow: the paper's eq. 7, M_eff = M_i M /(M_i + M) (bed discs "of the same material").
// infinite_mass: a fixed body of infinite mass, M_eff = M_i.
// half_flow_mass: a bed disc of half a flow disc's mass, M_eff = M_i (M/2) / (M_i + M/2).
enum class BedEffectiveMass { same_as_flow, infinite_mass, half_flow_mass };
// The readings of the paper's law where its text leaves a choice (docs/model.md#open-choices).
// Eq. 4's damping: on every overlap rate as written (always), or only while the contact closes.
enum class DampingPhase { always, closing };
// Eq. 6's slip: the physical relative surface velocity, or the rotation term R (w_i - w_j) as
// printed.
enum class SlipReading { physical, as_printed };
// Eq. 5's Coulomb cap mu |F_N|: on the total normal force, or on its elastic part.
enum class CoulombCap { total_normal_force, elastic_normal_force };
// The lever of the tangential force: centre to the middle of the overlap (r - xi/2), or R.
enum class LeverArm { contact_point, radius };
enum class FrictionLaw { none, haff_werner, cundall_strack };
// Rolling resistance (effects.rolling_resistance): a torque against the relative rolling rate.
enum class RollingLaw { none, constant_torque, viscous };
enum class IntegratorKind { gear_3_16, gear_3_20, velocity_verlet, verlet_exact_damping };
// When a contact opens or closes inside a step (integration.contact_onset): the forces as sampled
// at the step's state (sampled), or the damping scaled by the part of the step spent in contact
// and velocity Verlet's forces at velocities predicted to their time (resolved; docs/model.md).
enum class ContactOnset { sampled, resolved };
enum class InitialKind { lattice, file };
enum class GuardAction { stop, warn };
// How the flowing discs' radii are drawn (scene key particles.radius). `single`: the plain
// number R, every disc alike; the others are the distributions of setup/radii.hpp.
enum class RadiusLaw { single, uniform, normal, lognormal, bidisperse };
// What a bidisperse large_fraction counts: discs (number) or their area (volume, in 2D).
enum class FractionBasis { number, volume };
// The kernel of the coarse-grained fields (observe/coarse_grain.hpp).
enum class CgKernel { heaviside, gaussian, lucy };

// particles.radius as a distribution; every length in m. The bounds are part of every
// continuous law (min, max required): R is the smallest radius a disc can have and the lattice
// pitch must hold the largest, both known before any disc is drawn.
struct RadiusDistribution {
  RadiusLaw law = RadiusLaw::single;
  double min = 0, max = 0;        // uniform, normal, lognormal: every radius in [min, max]
  double mean = 0, std = 0;       // normal: of the untruncated normal
  double median = 0, sigma = 0;   // lognormal: exp(mu), and the std of ln r
  double small = 0, large = 0;    // bidisperse: the two radii, small < large
  double large_fraction = 0;      // bidisperse: in (0, 1), of `fraction_basis`
  FractionBasis fraction_basis = FractionBasis::number;

  bool is_single() const { return law == RadiusLaw::single; }
  // The smallest and largest radius a disc can be drawn with (for `single`, 0: see radius).
  double smallest() const { return law == RadiusLaw::bidisperse ? small : min; }
  double largest() const { return law == RadiusLaw::bidisperse ? large : max; }
};

struct Scene {
  struct Chute {
    double angle_deg = 20.0;  // inclination alpha, open interval (-90, 90)
    double length_R = 50.0;   // requested chute length L0 in units of R; the bed fit makes L >= L0
    double gravity = 9.81;    // |g| in m/s^2, >= 0 (0 gives a free box)
  } chute;

  struct Bed {
    BedType type = BedType::smooth;
    double radius_ratio = 0.66;  // R_S / R
    BedEffectiveMass effective_mass = BedEffectiveMass::same_as_flow;
    bool friction = true;  // false: bed contacts carry no tangential force (a frictionless bed)
  } bed;

  struct Particles {
    long count = 400;             // N (lattice start); with a file start, the file's row count
    double radius = 10.0;         // R in m; with a distribution, its smallest radius (the reference R)
    RadiusDistribution distribution;  // single: every disc has radius R
    double mass = 1.0;            // M in kg
    double inertia_factor = 0.5;  // I = f M R^2 (disc 1/2, sphere 2/5)
  } particles;

  struct Contact {
    std::string normal_law = "hertz";  // a name registered in core/contact_laws.hpp
    double k_N = 100.0;      // N / m^1.5 (Hertz laws) or N/m (linear); resolved from contact_time when given
    double gamma_N = 1000.0; // 1/s; resolved from restitution when given (hertz, linear)
    double alpha = 0.0;      // Tsuji's damping strength (hertz_tsuji), resolved from restitution
    double gamma_S = 300.0;  // 1/s (haff_werner)
    double mu = 0.5;
    double k_T = 0.0;        // N/m (cundall_strack)
    double gamma_T = 0.0;    // 1/s (cundall_strack)
    double mu_R = 0.0;       // rolling resistance coefficient (constant_torque)
    double eta_R = 0.0;      // N m s (viscous rolling resistance)
    // The physical form, when the scene gives it instead of k_N and gamma_N (NaN: not given).
    double restitution = NAN;   // e of a head-on collision of two flow discs
    double contact_time = NAN;  // s, of that collision
    double impact_speed = NAN;  // m/s, at which e and t_c hold (Hertz laws)
  } contact;

  // Which terms of the model exist (scene key effects.*). The YAML loader's defaults are all
  // off, so a scene pays only for what it names; these struct defaults are the paper's scene,
  // for scenes built in C++ (the tests).
  struct Effects {
    bool normal_damping = true;        // the gamma_N M_eff dxi/dt term of eq. 4
    bool clamp_normal_force = false;   // F_N >= 0 (no attraction while separating)
    DampingPhase damping_phase = DampingPhase::always;  // eq. 4's damping on which overlap rates
    SlipReading slip = SlipReading::physical;           // eq. 6
    CoulombCap coulomb_cap = CoulombCap::total_normal_force;  // eq. 5
    LeverArm lever_arm = LeverArm::contact_point;
    FrictionLaw friction = FrictionLaw::haff_werner;  // eq. 5, or the tangential spring
    RollingLaw rolling = RollingLaw::none;
    bool rotation = true;              // angular degrees of freedom; exist exactly with friction
    bool gravity = true;               // eqs. 1-2 with |g| = chute.gravity
  } effects;

  struct Initial {
    InitialKind kind = InitialKind::lattice;
    double spacing_R = 2.2;           // lattice constant in R, > 2 so discs start apart
    double disturbance_R = 0.05;      // each coordinate displaced uniformly in [-d, d] R
    double first_row_height_R = 2.5;  // centre height of the lowest row above y = 0, in R
    std::string file;                 // with kind == file: CSV or HDF5, path as resolved
  } initial;

  struct Integration {
    IntegratorKind integrator = IntegratorKind::gear_3_16;
    double dt = 0.001;  // s
    long steps = 0;     // number of steps (from `steps` or `end_time / dt`)
    ContactOnset contact_onset = ContactOnset::sampled;
  } integration;

  // Struct defaults as for Effects: the YAML loader's defaults are 0 (off unless asked).
  struct Output {
    long energy_interval = 100;       // steps between energy samples (0: none)
    long trajectory_interval = 1000;  // steps between trajectory frames (0: none)
    long flush_interval = 10000;      // steps between HDF5 flushes
  } output;

  // Observables beyond energies and trajectories; each runs only when its interval is > 0.
  // Profiles: height bins [k w, (k+1) w) above the bed's centre line (paper figs. 5-7).
  struct Profiles {
    long interval = 0;          // steps between sampled frames (0: off)
    long average = 1;           // sampled frames averaged into one written profile
    double bin_width_R = 1.0;   // w / R
    double height_R = 80.0;     // top of the last bin / R; centres above are counted, not binned
  } profiles;

  // Clusters (paper section 3.2): pairs within lambda R for at least min_steps consecutive steps.
  struct Clusters {
    long interval = 0;          // steps between written cluster frames (0: off)
    double lambda = 2.2;
    long min_steps = 5000;      // the paper's 5000 steps of 1e-3 s
    long check_interval = 1;    // steps between pair checks (1: every step, as the paper)
  } clusters;

  // Coarse-grained continuum fields in height (observe/coarse_grain.hpp): stress, mu, I, ...
  struct CoarseGrain {
    long interval = 0;             // steps between sampled frames (0: off)
    long average = 1;              // sampled frames averaged into one written record
    CgKernel kernel = CgKernel::lucy;
    double width_R = 1.0;          // w / R: Lucy's standard deviation, the Gaussian's sigma (cut at 3 w)
    double bin_width_R = 0.5;      // D / R
    double height_R = 80.0;        // top of the last bin / R
    double steady_tolerance = 0.0; // per-height steadiness between consecutive records (0: off)
  } coarse_grain;

  // The contact list per frame (pair, forces, overlap), for force-network pictures.
  struct ContactOutput {
    long interval = 0;  // steps between written frames (0: off)
  } contacts;

  // Regime markers on the kinetic-energy series (regime.hpp).
  struct Regime {
    bool detect_kink = false;
    double kink_after_time = 10.0;      // s: the fall and landing come first
    double kink_min_slope_ratio = 3.0;
    double kink_min_sharpness = 2.0;
    double steady_tolerance = 0.0;      // relative change of mean T between windows (0: off)
    double steady_window = 10.0;        // s
    bool stop_at_steady = false;
  } regime;

  // Checked after every step by the kernel (engine.cpp): the state is still physical.
  struct Guards {
    double max_overlap = 1.0;        // overlap / smaller radius of the pair
    double max_step_fraction = 0.5;  // distance moved per step / own radius
    double max_energy_residual = 0.1;  // |E(t) - E(0)| / (dissipated + kinetic + elastic), at energy samples
    GuardAction on_trip = GuardAction::stop;
  } guards;

  std::uint64_t seed = 1;  // seeds the rough bed and the lattice disturbance
};

// A scene as loaded: the resolved values plus what the output file must record.
struct LoadedScene {
  Scene scene;
  std::string source_path;    // the scene file as named on the command line
  std::string verbatim_yaml;  // the file's bytes, unchanged
  std::string resolved_yaml;  // every key with its value after defaults and --set overrides
  std::vector<std::string> overrides;  // the --set arguments, in order
};

// Keys a scene may leave out hold NaN (Scene::Contact's physical form).
inline bool given(double value) { return !std::isnan(value); }

std::string to_string(BedType);
std::string to_string(BedEffectiveMass);
std::string to_string(FrictionLaw);
std::string to_string(DampingPhase);
std::string to_string(SlipReading);
std::string to_string(CoulombCap);
std::string to_string(LeverArm);
std::string to_string(RollingLaw);
std::string to_string(IntegratorKind);
std::string to_string(ContactOnset);
std::string to_string(InitialKind);
std::string to_string(GuardAction);
std::string to_string(RadiusLaw);
std::string to_string(FractionBasis);
std::string to_string(CgKernel);

}  // namespace chute
