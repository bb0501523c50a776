#pragma once
// The layout of a run's HDF5 file: the names and shapes src/io writes and reads, in one place.
// HDF5 C API 1.10; libver bounds left at the default, no SWMR. The observables that declare
// their own datasets (core/output.hpp: profiles, clusters, regime) are described where they
// declare them (src/observe/observers.cpp).
// ---------------------------------------------------------------------------------------------
// Output file layout (H5MD 1.1 conventions; every string is a variable-length UTF-8 string;
// "unit" attributes are strings; "frames" grows by one per append; N = flowing discs,
// Nbed = fixed bed discs, L = fitted chute length in m)
//
// /h5md                                  attr version = int32[2] {1, 1}
//   author                               attr name = "chute-sim user"
//   creator                              attr name = "chute-sim", version = program version
// /particles
//   flow                                 the flowing discs
//     box                                attr dimension = int32 2,
//                                        attr boundary = string[2] {"periodic", "none"}
//       edges        double[2] {L, 0}    attr unit "m", attr note (y edge unbounded, unused)
//     position/step  int64 (frames)      simulation step of each frame
//     position/time  double (frames)     attr unit "s"
//     position/value double (frames,N,2) attr unit "m"; x wrapped into [0, L)
//     image/{step,time}                  hard links to position/{step,time}
//     image/value    int32 (frames,N,2)  periodic image count; unwrapped x = x + image*L;
//                                        the y column is always 0
//     velocity/{step,time}               hard links to position/{step,time}
//     velocity/value double (frames,N,2) attr unit "m/s"
//     angular_velocity/{step,time}       hard links to position/{step,time}
//     angular_velocity/value double (frames,N)  attr unit "rad/s", counter-clockwise positive
//     radius             double (N)      attr unit "m"
//     mass               double (N)      attr unit "kg"
//     moment_of_inertia  double (N)      attr unit "kg m^2"
//   bed                                  the fixed bed discs; attr bed_type (string)
//     box                                as /particles/flow/box
//     position           double (Nbed,2) attr unit "m" (Nbed may be 0: shape (0, 2))
//     radius             double (Nbed)   attr unit "m"
// /observables/energy/<name>             <name> in kinetic_translational, kinetic_rotational,
//                                        elastic, potential_gravity, dissipated_normal,
//                                        dissipated_tangential, total; attr description
//     step   int64 (frames)              in kinetic_translational; hard links in the others
//     time   double (frames)             attr unit "s"; shared the same way
//     value  double (frames)             attr unit "J"; total = sum of the six others
// /parameters                            attrs program_version, integrator, effect_set, kernel,
//                                        scene_path, height_origin, created_utc (strings);
//                                        dt_s, chute_length_m, angle_deg, gravity_m_s2 (double)
//   scene_yaml           string (scalar) the scene file, verbatim
//   scene_resolved_yaml  string (scalar) every key after defaults and --set overrides
//   overrides            string (n)      the --set arguments in order (may have n = 0)
//   run_status                           attrs status (string, a name of core/kinds.hpp's
//                                        RunStatus: "running" while the run is going, then
//                                        "completed" | "steady_state" | "numerical_failure" |
//                                        "interrupted" | "io_failure"), last_step (int64),
//                                        message (string)
// /last_good                             attrs step (int64; -1 while it is rewritten), time, note:
//                                        the last state that passed every guard, overwritten in
//                                        place at step 0, at every checkpoint and at the first
//                                        chunk end 200 steps after the last (so it is at most 400
//                                        steps behind); the run keeps no copy in memory
//   position, velocity  double (N,2)     attr unit "m", "m/s"
//   image               double (N,2)     periodic image count as in /particles/flow; y column 0
//   angular_velocity    double (N)       attr unit "rad/s"
// /failure                               only after a guard stopped the run: attrs guard, trip_step,
//                                        value, limit, message, last_good_step, last_good_time;
//                                        particles double (k); /last_good's four datasets, moved
//                                        here (then /last_good is gone)
//
// Storage: time-series datasets are chunked and extendible in the frame dimension. Trajectory
// values use shuffle + deflate level 1 with chunks of exactly one frame (for large N split along
// the disc dimension, at most 512 KiB), so no compressed chunk is ever rewritten;
// step/time and the energy series are uncompressed with 1024-frame chunks. The file is
// flushed right after the metadata and static data are written, and after every run status
// update.
//
// Reading discs (read_discs_hdf5, e.g. an initial state from a file): a chute-sim output gives
// the last frame of /particles/flow/{position,velocity,angular_velocity}/value (wrapped x) with
// /particles/flow/{radius,mass}; any other HDF5 file must hold top-level datasets position (N,2),
// radius (N), mass (N) and optionally velocity (N,2) and angular_velocity (N) (missing: zeros).
// Any numeric type is accepted (converted to double).
// ---------------------------------------------------------------------------------------------

#include <array>

namespace chute::layout {

inline constexpr std::size_t kTargetChunkBytes = 512 * 1024;
inline constexpr std::size_t kMaxChunkFrames = 1024;
// The datasets of /last_good and so of /failure.
inline constexpr std::array<const char*, 4> kLastGoodArrays = {"position", "image", "velocity", "angular_velocity"};


struct EnergySpec {
  const char* name;
  const char* description;
};

inline constexpr std::array<EnergySpec, 7> kEnergies = {{
    {"kinetic_translational", "translational kinetic energy, sum of m |v|^2 / 2 over the flowing discs"},
    {"kinetic_rotational", "rotational kinetic energy, sum of I omega^2 / 2 over the flowing discs"},
    {"elastic", "elastic energy stored in the current contact deformations"},
    {"potential_gravity",
     "gravitational potential energy, -sum m g.r over the flowing discs on unwrapped positions"},
    {"dissipated_normal", "cumulative energy dissipated by normal damping since t=0"},
    {"dissipated_tangential", "cumulative energy dissipated by tangential friction since t=0"},
    {"total", "sum of the six other energy series; constant up to integration error"},
}};

// Where the energy series' shared step and time live (the other series hard-link them).
inline constexpr const char* kEnergyStepPath = "/observables/energy/kinetic_translational/step";

}  // namespace chute::layout
