#!/usr/bin/python3
"""Write a LAMMPS data file and pair_coeff include from a chute-sim HDF5 output.

The state is chute-sim's own: frame FRAME (default 0, the initial state) of
/particles/flow/{position,velocity,angular_velocity}/value with /particles/flow/{radius,mass},
and the fixed bed /particles/bed/{position,radius}; the chute length is
/parameters@chute_length_m. Both codes therefore start from the identical state.

Atom types: 1 = flowing discs, 2 = bed discs (group 'bed' in the deck: never integrated, so
they keep their position; their mass stays 1 kg so that LAMMPS's pair granular uses
m_eff = m_i m_j / (m_i + m_j) = M/2 for bed contacts, the paper's eq. 7 and chute-sim's
bed.effective_mass: same_as_flow. A `fix freeze` bed would make LAMMPS use m_eff = m_i).

Constant mapping (chute-sim F = k_N xi^1.5, no radius dependence; contact.normal_law linear,
F = k_N xi, is LAMMPS's hooke with k = k_N for every pair):
  LAMMPS hertz: F_ne = k a xi, a = sqrt(R_eff xi), R_eff = r_i r_j / (r_i + r_j)
      => k = k_N / sqrt(R_eff), one value per type pair (flow-flow, flow-bed).
  damping mass_velocity: F_nd = -eta_n0 m_eff v_n   => eta_n0 = gamma_N.
  tangential linear_nohistory x_gamma_t mu: damping_t = x_gamma_t eta_n0 m_eff, capped at
      mu |F_n,total|                                 => x_gamma_t = gamma_S / gamma_N, mu = mu.
  effects.clamp_normal_force: true                   => limit_damping (F_n,total >= 0).
  effects.friction: cundall_strack (k_T, gamma_T, mu) => tangential linear_history k_T x_t mu with
      x_t = gamma_T / gamma_N: LAMMPS's tangential dashpot is x_t times the normal damping
      prefactor (eta_n0 m_eff for mass_velocity), chute-sim's gamma_T m_eff. Both: stretch
      += v_t dt before the force, F_t = -k_T s - damping v_t capped at mu |F_n,total| (damping
      included, as chute-sim's |F_N|), the stretch then reset to -(F_cap + damping v_t) / k_T;
      LAMMPS's linear_history does not scale k_t with the contact radius (mindlin does).
  effects.rolling_resistance: not mapped (the script stops).
  Not mapped: the slip velocity. LAMMPS uses v_t - (r_i w_i + r_j w_j) x n with the full radii,
  chute-sim the lever arms r - xi/2 (docs/model.md); torques use r - xi/2 in both.
usage: make_data.py chute.h5 data.lmp pair.in [--frame F] [--kN 100 --gammaN 1000 --gammaS 300 --mu 0.5]
"""
import argparse
import math

import h5py
import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("h5")
    ap.add_argument("data")
    ap.add_argument("pair")
    ap.add_argument("--frame", type=int, default=0)
    ap.add_argument("--kN", type=float, default=None, help="default: from the file's resolved scene")
    ap.add_argument("--gammaN", type=float, default=None)
    ap.add_argument("--gammaS", type=float, default=None)
    ap.add_argument("--mu", type=float, default=None)
    a = ap.parse_args()

    f = h5py.File(a.h5, "r")
    flow = f["particles/flow"]
    pos = flow["position/value"][a.frame]
    vel = flow["velocity/value"][a.frame]
    omega = flow["angular_velocity/value"][a.frame]
    rad = flow["radius"][:]
    mass = flow["mass"][:]
    bed_pos = f["particles/bed/position"][:]
    bed_rad = f["particles/bed/radius"][:]
    length = float(f["parameters"].attrs["chute_length_m"])
    # Contact constants from the run's own resolved scene (simple 'key: value' lines).
    resolved = f["parameters/scene_resolved_yaml"][()]
    resolved = resolved.decode() if isinstance(resolved, bytes) else str(resolved)
    consts = {}
    section = ""
    for line in resolved.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if not line.startswith(" "):
            section = line.split(":")[0].strip()
            continue
        key, _, val = line.strip().partition(":")
        consts[section + "." + key.strip()] = val.split("#")[0].strip()
    kN = a.kN if a.kN is not None else float(consts["contact.k_N"])
    gN = a.gammaN if a.gammaN is not None else float(consts["contact.gamma_N"])
    gS = a.gammaS if a.gammaS is not None else float(consts.get("contact.gamma_S", "nan"))
    mu = a.mu if a.mu is not None else float(consts["contact.mu"])
    if consts.get("bed.effective_mass", "same_as_flow") != "same_as_flow":
        raise SystemExit("make_data.py: only bed.effective_mass: same_as_flow is mapped")
    # effects.clamp_normal_force: true (F_N >= 0) is pair granular's limit_damping keyword.
    clamp = " limit_damping" if consts.get("effects.clamp_normal_force", "false") == "true" else ""
    friction = consts.get("effects.friction", "haff_werner")
    if friction == "cundall_strack":
        kT = float(consts["contact.k_T"])
        gT = float(consts.get("contact.gamma_T", "0") or "0")
        if gT > 0 and gN <= 0:
            raise SystemExit("make_data.py: gamma_T > 0 needs gamma_N > 0 (LAMMPS scales the tangential damping by it)")
        tangential = f"tangential linear_history {kT!r} {(gT / gN if gN > 0 else 0.0)!r} {mu!r}"
    elif friction == "haff_werner":
        tangential = None  # below, needs gamma_S
    else:
        raise SystemExit(f"make_data.py: effects.friction {friction} is not mapped")
    if consts.get("effects.rolling_resistance", "none") != "none":
        raise SystemExit("make_data.py: effects.rolling_resistance is not mapped")
    normal_law = consts.get("contact.normal_law", "hertz")
    if normal_law not in ("hertz", "linear"):
        raise SystemExit("make_data.py: contact.normal_law hertz and linear are mapped, not " + normal_law)
    if consts.get("particles.inertia_factor", "0.5") not in ("0.5",):
        raise SystemExit("make_data.py: fix nve/sphere disc needs inertia_factor 0.5")

    if len(set(np.round(rad, 12))) != 1 or len(set(np.round(bed_rad, 12))) > 1:
        raise SystemExit("make_data.py: one flow radius and one bed radius expected")
    R, RS = float(rad[0]), float(bed_rad[0]) if len(bed_rad) else float(rad[0])
    n, nb = len(rad), len(bed_rad)
    ytop = float(pos[:, 1].max()) + 2 * R
    ybot = -2 * R

    with open(a.data, "w") as out:
        out.write(f"chute-sim state from {a.h5} frame {a.frame}: {n} flow discs (type 1), {nb} bed discs (type 2)\n\n")
        out.write(f"{n + nb} atoms\n2 atom types\n\n")
        out.write(f"0 {length!r} xlo xhi\n{ybot!r} {ytop!r} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        out.write("Atoms # sphere\n\n")
        # id type diameter density x y z; the mass is set in the deck (set type N mass), the
        # density column is only a placeholder.
        for i in range(n):
            out.write(f"{i + 1} 1 {2 * rad[i]!r} 1.0 {pos[i, 0]!r} {pos[i, 1]!r} 0.0\n")
        for k in range(nb):
            out.write(f"{n + k + 1} 2 {2 * bed_rad[k]!r} 1.0 {bed_pos[k, 0]!r} {bed_pos[k, 1]!r} 0.0\n")
        out.write("\nVelocities\n\n")
        for i in range(n):
            out.write(f"{i + 1} {vel[i, 0]!r} {vel[i, 1]!r} 0.0 0.0 0.0 {omega[i]!r}\n")
        for k in range(nb):
            out.write(f"{n + k + 1} 0.0 0.0 0.0 0.0 0.0 0.0\n")

    reff_ff = R * R / (R + R)
    reff_fb = R * RS / (R + RS)
    # linear: LAMMPS hooke, F_ne = k xi with k = k_N for every pair
    k_ff = kN / math.sqrt(reff_ff) if normal_law == "hertz" else kN
    k_fb = kN / math.sqrt(reff_fb) if normal_law == "hertz" else kN
    model = "hertz" if normal_law == "hertz" else "hooke"
    law_text = f"{kN} xi^1.5" if normal_law == "hertz" else f"{kN} xi"
    xg = gS / gN
    if tangential is None:
        tangential = f"tangential linear_nohistory {xg!r} {mu!r}"
    with open(a.pair, "w") as out:
        out.write(f"# generated by make_data.py from {a.h5}\n")
        if friction == "cundall_strack":
            out.write(f"# chute-sim: F_N = {law_text} + {gN} m_eff xi_dot, F_T = -k_T s - gamma_T m_eff v_t capped at "
                      f"{mu} |F_N| (cundall_strack, k_T = {kT}, gamma_T = {gT})\n")
        else:
            out.write(f"# chute-sim: F_N = {law_text} + {gN} m_eff xi_dot, F_S = min({gS} m_eff |v_t|, {mu} |F_N|)\n")
        if model == "hertz":
            out.write(f"# LAMMPS hertz k = k_N / sqrt(R_eff): flow-flow R_eff = {reff_ff!r} m, flow-bed R_eff = {reff_fb!r} m\n")
        out.write(f"variable flow_mass equal {float(mass[0])!r}\n")
        out.write(f"pair_coeff 1 1 {model} {k_ff!r} {gN!r} damping mass_velocity {tangential}{clamp}\n")
        out.write(f"pair_coeff 1 2 {model} {k_fb!r} {gN!r} damping mass_velocity {tangential}{clamp}\n")
        out.write(f"# bed-bed pairs are excluded from the neighbour list (neigh_modify exclude); coefficients only to satisfy pair_coeff\n")
        k_bb = kN / math.sqrt(RS / 2) if model == "hertz" else kN
        out.write(f"pair_coeff 2 2 {model} {k_bb!r} {gN!r} damping mass_velocity {tangential}{clamp}\n")
    if len(set(mass)) != 1:
        raise SystemExit("make_data.py: one flow mass expected")
    print(f"make_data: {n} flow + {nb} bed discs, L = {length!r} m, k_ff = {k_ff:.6g}, k_fb = {k_fb:.6g}")


if __name__ == "__main__":
    main()
