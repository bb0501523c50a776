#!/usr/bin/python3
"""Renders the paper's figures from a reproduce-paper.sh output directory.

Usage: /usr/bin/python3 scripts/analysis/paper_figures.py OUT
  reads OUT/runs/<case>/seed<k>.h5 and writes PNGs (100 dpi, 6x4 in) to OUT/figures:
  fig03_smooth_energy.png, fig12_rough_energy.png, fig17_steady_energy.png
      kinetic translational and rotational energy vs time; each seed thin, median bold; a circle
      on a seed's curve at its detected kink, a triangle at its steady-state time
      (/observables/regime); the y range ignores t < 20 s (the fall and landing).
  fig04_smooth_snapshot_90s.png, fig08_smooth_snapshot_110s.png, fig13_rough_snapshot_80s.png
      seed 1, the trajectory frame nearest the paper's time; flow discs as circles, bed discs
      grey, a line from each centre along its velocity, length |v|/max|v| * R (the fastest
      disc's line is its radius); cluster members (cluster_id >= 0) bold. When seed 1 has a
      detected kink: fig04b/fig08b snapshots at kink - 5 s and kink + 5 s.
  fig05/06/07_smooth_{area_fraction,velocity_x,cluster_density}_90s.png, fig09/10/11 at 110 s,
  fig14/15/16 rough at 80 s: profile of the 5 s window containing that time, median over
      seeds (bold) with the interquartile band; h (height above the bed centre line) on x.
  fig06b_smooth_profiles_kink.png: the three profiles in the window ending before each seed's
      own kink and the window starting after it (seeds with a detected kink only).
  figC03/C04/C08/C05: the clamped-force variant (smooth-20-clamp), whose energy has a kink: its
      energy, snapshots 5 s before and after the first kinked seed's kink, and the profiles
      before/after each seed's kink.
  figV1..V6: variants of smooth-20 (N per disc, R, clamp, bed mass, dt, gear): medians and IQR
      bands of the translational kinetic energy.
A requested time beyond a run's end uses the nearest available record; the title then shows the
time used. Missing cases are skipped with a message.
"""
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.patches import Circle
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import chute_data as cd  # noqa: E402

DPI = 100
CLIP_T = 20.0   # s: y ranges of energy plots ignore the fall and landing before this
SIZE = (6, 4)


def seeds_label(runs):
    s = [r.seed for r in runs]
    if not s:
        return "no seeds"
    if s == list(range(s[0], s[0] + len(s))):
        return f"seeds {s[0]}-{s[-1]} (n={len(s)})" if len(s) > 1 else f"seed {s[0]}"
    return "seeds " + ",".join(map(str, s))


def save(fig, out, name):
    path = os.path.join(out, "figures", name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print("wrote", path)


def energy_figure(out, case, runs, name, title):
    fig, axes = plt.subplots(2, 1, figsize=SIZE, sharex=True,
                             gridspec_kw={"height_ratios": [3, 1.3]})
    for ax, key, lab in ((axes[0], "kinetic_translational", "T (translational) [J]"),
                         (axes[1], "kinetic_rotational", "T_rot [J]")):
        tg, Y = cd.common_series(runs, key)
        for r, y in zip(runs, Y):
            ax.plot(tg, y, lw=0.5, alpha=0.6)
            if key == "kinetic_translational" and r.regime.get("steady_reached", False):
                st = float(r.regime.get("steady_time_s", np.nan))
                ax.plot([st], [r.energy_at(key, st)], "v", ms=5, color="C2")
            if key == "kinetic_translational" and r.kink_detected:
                kt = r.kink_time
                ax.plot([kt], [r.energy_at(key, kt)], "o", ms=4, mfc="none", mec="k")
        if len(tg):
            _, med, _ = cd.quartiles(Y)
            ax.plot(tg, med, "k", lw=2, label="median over seeds")
        ax.set_ylabel(lab)
        late = tg >= CLIP_T
        if late.any() and np.isfinite(Y[:, late]).any():
            ax.set_ylim(0, 1.1 * np.nanmax(Y[:, late]))   # the initial fall (t < 10 s) is clipped
    nk = sum(r.kink_detected for r in runs)
    axes[0].plot([], [], "o", mfc="none", mec="k", label=f"detected kink ({nk}/{len(runs)})")
    ns = sum(bool(r.regime.get("steady_reached", False)) for r in runs)
    if any(r.regime.get("steady_searched", False) for r in runs):
        axes[0].plot([], [], "v", color="C2", label=f"steady state reached ({ns}/{len(runs)})")
    axes[0].legend(fontsize=7, loc="upper left")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{title}: {case}, {seeds_label(runs)}\nthin: each seed, bold: median; "
                      "y range from t >= 20 s (fall clipped)",
                      fontsize=9)
    fig.tight_layout()
    save(fig, out, name)


def snapshot_figure(out, case, run, t, name, title):
    i = run.frame_index(t)
    if i is None:
        print(f"skip {name}: no trajectory in {run.path}")
        return
    tt, pos, vel, cid = run.frame(i)
    R = run.radius
    fig, ax = plt.subplots(figsize=SIZE)
    bed = [Circle((x, y), r) for (x, y), r in zip(run.bed_pos, run.bed_radius)]
    ax.add_collection(PatchCollection(bed, facecolor="0.75", edgecolor="0.5", lw=0.3))
    member = (cid >= 0) if cid is not None else np.zeros(len(R), bool)
    circ = [Circle((x, y), r) for (x, y), r in zip(pos, R)]
    lw = np.where(member, 1.4, 0.3)
    ax.add_collection(PatchCollection(circ, facecolor="none", edgecolor="k", linewidths=lw))
    if vel is not None:
        sp = np.hypot(vel[:, 0], vel[:, 1])
        vmax = sp.max() if sp.max() > 0 else 1.0
        ends = pos + vel / vmax * R[:, None]
        ax.add_collection(LineCollection(np.stack([pos, ends], axis=1), colors="C3", lw=0.6))
    ax.set_aspect("equal")
    ax.set_xlim(0, run.L)
    top = max(pos[:, 1].max() + R.max(), 5 * R.max())
    ax.set_ylim(-run.bed_radius.max() if len(run.bed_radius) else -R.max(), top)
    ax.set_xlabel("x along the chute [m] (flow to the left)")
    ax.set_ylabel("h [m]")
    ncl = len(set(cid[cid >= 0])) if cid is not None else 0
    vtxt = f", max|v| = {vmax:.1f} m/s" if vel is not None else ""
    ax.set_title(f"{title}\n{case} seed {run.seed}, t = {tt:.1f} s; bold: in a cluster "
                 f"({member.sum()} discs, {ncl} clusters){vtxt}", fontsize=8)
    fig.tight_layout()
    save(fig, out, name)


PROFILE_LABEL = {"area_fraction": "area fraction", "velocity_x": "v_x [m/s] (negative = downhill)",
                 "cluster_density": "cluster density (fraction in a cluster)"}


def profile_stack(runs, quantity, pick):
    """(h, array (runs, bins), list of window strings) for record index pick(run)."""
    rows, wins, h = [], [], None
    for r in runs:
        if r.profiles is None or quantity not in r.profiles:
            continue
        j = pick(r)
        if j is None:
            continue
        hc = r.bin_centres()
        if h is None:
            h = hc
        if len(hc) != len(h):
            continue
        rows.append(r.profiles[quantity][j])
        wins.append((r.profiles["window_start"][j], r.profiles["window_end"][j]))
    if not rows:
        return None, None, []
    return h, np.array(rows, dtype=float), wins


def trim_top(h, *arrays, af=None):
    """Index range up to the highest bin with any area fraction (plus one bin)."""
    if af is None:
        return slice(None)
    nz = np.nonzero(np.nan_to_num(np.nanmax(af, axis=0)) > 1e-4)[0]
    return slice(0, (nz[-1] + 2) if len(nz) else len(h))


def profile_figure(out, case, runs, t, quantity, name, title):
    h, Y, wins = profile_stack(runs, quantity, lambda r: r.profile_record(t, "contains"))
    if h is None:
        print(f"skip {name}: no profiles")
        return
    _, AF, _ = profile_stack(runs, "area_fraction", lambda r: r.profile_record(t, "contains"))
    sl = trim_top(h, af=AF)
    q1, med, q3 = cd.quartiles(Y)
    fig, ax = plt.subplots(figsize=SIZE)
    ax.fill_between(h[sl], q1[sl], q3[sl], color="C0", alpha=0.3, label="interquartile range")
    ax.plot(h[sl], med[sl], "C0", lw=2, label="median over seeds")
    ax.set_xlabel("h above the bed centre line [m]")
    ax.set_ylabel(PROFILE_LABEL[quantity])
    if quantity in ("area_fraction", "cluster_density"):
        ax.set_ylim(-0.02, 1.05)
    w0 = np.median([w[0] for w in wins]); w1 = np.median([w[1] for w in wins])
    ax.set_title(f"{title}\n{case}, {seeds_label(runs)}, window {w0:.1f}-{w1:.1f} s "
                 f"(requested t = {t:g} s); band: IQR over seeds", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, out, name)


def kink_profiles_figure(out, case, runs, name):
    kr = [r for r in runs if r.kink_detected and r.profiles is not None]
    if not kr:
        print(f"skip {name}: no seed with a detected kink in {case}")
        return
    fig, axes = plt.subplots(1, 3, figsize=(9, 3.6))
    for ax, q in zip(axes, ("area_fraction", "velocity_x", "cluster_density")):
        for lab, kind, col in (("before kink", "before", "C0"), ("after kink", "after", "C3")):
            h, Y, _ = profile_stack(kr, q, lambda r, k=kind: r.profile_record(r.kink_time, k))
            if h is None:
                continue
            _, AF, _ = profile_stack(kr, "area_fraction",
                                     lambda r, k=kind: r.profile_record(r.kink_time, k))
            sl = trim_top(h, af=AF)
            q1, med, q3 = cd.quartiles(Y)
            ax.fill_between(h[sl], q1[sl], q3[sl], color=col, alpha=0.25)
            ax.plot(h[sl], med[sl], col, lw=1.8, label=f"{lab} (n={len(Y)})")
        ax.set_xlabel("h [m]")
        ax.set_title(PROFILE_LABEL[q], fontsize=8)
        if q in ("area_fraction", "cluster_density"):
            ax.set_ylim(-0.02, 1.05)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{case}: 5 s windows ending before / starting after each seed's own kink; "
                 f"median, band IQR over {len(kr)} seeds with a kink", fontsize=8)
    fig.tight_layout()
    save(fig, out, name)


def variant_figure(out, cases, names, labels, name, title, per_disc=False):
    present = [(c, l) for c, l in zip(names, labels) if c in cases]
    if len(present) < 2:
        print(f"skip {name}: cases missing ({names})")
        return
    fig, ax = plt.subplots(figsize=SIZE)
    ymax = 0.0
    for k, (c, l) in enumerate(present):
        runs = cases[c]
        tg, Y = cd.common_series(runs, "kinetic_translational", per_disc=per_disc)
        q1, med, q3 = cd.quartiles(Y)
        ax.fill_between(tg, q1, q3, color=f"C{k}", alpha=0.25)
        nk = sum(r.kink_detected for r in runs)
        bad = sum(not r.ok for r in runs)
        ax.plot(tg, med, f"C{k}", lw=1.8,
                label=f"{l}: n={len(runs)}, kinks {nk}/{len(runs)}" + (f", {bad} failed" if bad else ""))
        late = tg >= CLIP_T
        if late.any() and np.isfinite(q3[late]).any():
            ymax = max(ymax, 1.1 * np.nanmax(q3[late]))
    if ymax > 0:
        ax.set_ylim(0, ymax)   # the initial fall (t < 10 s) is clipped
    ax.set_xlabel("t [s]")
    ax.set_ylabel("T per disc [J]" if per_disc else "T (translational) [J]")
    ax.set_title(f"{title}\nmedian over seeds, band: interquartile range over seeds; "
                 "y range from t >= 20 s", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, out, name)


def main(argv):
    if len(argv) != 2:
        print(__doc__)
        return 1
    out = argv[1]
    os.makedirs(os.path.join(out, "figures"), exist_ok=True)
    import glob
    for old in glob.glob(os.path.join(out, "figures", "fig*.png")):
        os.remove(old)   # every figure is redrawn; a figure not drawn now must not linger
    cases = cd.load_cases(out)
    if not cases:
        print(f"no runs under {out}/runs")
        return 1
    for c, runs in cases.items():
        bad = [f"seed{r.seed}:{r.status}" for r in runs if not r.ok]
        if bad:
            print(f"note: {c}: {' '.join(bad)}")

    S, Rb, T = cases.get("smooth-20"), cases.get("rough-20"), cases.get("steady-10")
    if S:
        energy_figure(out, "smooth-20", S, "fig03_smooth_energy.png", "Fig. 3: smooth bed, 20°")
        s1 = S[0]
        snapshot_figure(out, "smooth-20", s1, 90, "fig04_smooth_snapshot_90s.png", "Fig. 4: smooth bed, low-energy regime")
        snapshot_figure(out, "smooth-20", s1, 110, "fig08_smooth_snapshot_110s.png", "Fig. 8: smooth bed, high-energy regime")
        if s1.kink_detected:
            kt = s1.kink_time
            snapshot_figure(out, "smooth-20", s1, kt - 5, "fig04b_smooth_snapshot_kink-5s.png", f"smooth bed, 5 s before seed {s1.seed}'s kink ({kt:.1f} s)")
            snapshot_figure(out, "smooth-20", s1, kt + 5, "fig08b_smooth_snapshot_kink+5s.png", f"smooth bed, 5 s after seed {s1.seed}'s kink ({kt:.1f} s)")
        for t, nums, reg in ((90, (5, 6, 7), "low-energy regime"), (110, (9, 10, 11), "high-energy regime")):
            for n, q in zip(nums, ("area_fraction", "velocity_x", "cluster_density")):
                profile_figure(out, "smooth-20", S, t, q, f"fig{n:02d}_smooth_{q}_{t}s.png",
                               f"Fig. {n}: smooth bed, {reg}, {PROFILE_LABEL[q].split(' [')[0]}")
        kink_profiles_figure(out, "smooth-20", S, "fig06b_smooth_profiles_kink.png")
    # The clamped normal force (no attraction) is the variant whose energy rises with a kink as
    # in the paper: the same figure set for it, around each seed's own kink.
    C = cases.get("smooth-20-clamp")
    if C:
        energy_figure(out, "smooth-20-clamp", C, "figC03_clamp_energy.png", "Fig. 3, clamped F_N >= 0: smooth bed, 20°")
        c1 = next((r for r in C if r.kink_detected), C[0])
        if c1.kink_detected:
            kt = c1.kink_time
            snapshot_figure(out, "smooth-20-clamp", c1, kt - 5, "figC04_clamp_snapshot_kink-5s.png",
                            f"Fig. 4, clamped: 5 s before seed {c1.seed}'s kink ({kt:.1f} s)")
            snapshot_figure(out, "smooth-20-clamp", c1, kt + 5, "figC08_clamp_snapshot_kink+5s.png",
                            f"Fig. 8, clamped: 5 s after seed {c1.seed}'s kink ({kt:.1f} s)")
        kink_profiles_figure(out, "smooth-20-clamp", C, "figC05_clamp_profiles_kink.png")
    if Rb:
        energy_figure(out, "rough-20", Rb, "fig12_rough_energy.png", "Fig. 12: rough bed, 20°")
        snapshot_figure(out, "rough-20", Rb[0], 80, "fig13_rough_snapshot_80s.png", "Fig. 13: rough bed")
        for n, q in zip((14, 15, 16), ("area_fraction", "velocity_x", "cluster_density")):
            profile_figure(out, "rough-20", Rb, 80, q, f"fig{n}_rough_{q}_80s.png",
                           f"Fig. {n}: rough bed, {PROFILE_LABEL[q].split(' [')[0]}")
    if T:
        energy_figure(out, "steady-10", T, "fig17_steady_energy.png", "Fig. 17: smooth bed, 10° (steady state)")
    variant_figure(out, cases, ["smooth-20-N250", "smooth-20", "smooth-20-N1000"], ["N=250", "N=400", "N=1000"],
                   "figV1_variant_N.png", "smooth 20°: number of discs (energy per disc)", per_disc=True)
    variant_figure(out, cases, ["smooth-20", "smooth-20-R20"], ["R=10 m", "R=20 m"],
                   "figV2_variant_radius.png", "smooth 20°: disc radius")
    variant_figure(out, cases, ["smooth-20", "smooth-20-clamp"], ["literal F_N (attraction allowed)", "F_N clamped >= 0"],
                   "figV3_variant_clamp.png", "smooth 20°: normal force law")
    variant_figure(out, cases, ["smooth-20", "smooth-20-infmass"], ["bed M_eff = M/2", "bed M_eff = M (infinite-mass bed)"],
                   "figV4_variant_bed_mass.png", "smooth 20°: effective mass of bed contacts")
    variant_figure(out, cases, ["smooth-20", "smooth-20-dt2.5e-4"], ["dt = 1e-3 s", "dt = 2.5e-4 s"],
                   "figV5_variant_dt.png", "smooth 20°: time step (verlet-exact-damping)")
    variant_figure(out, cases, ["smooth-20", "smooth-20-gear"], ["verlet-exact-damping, dt = 1e-3 s", "gear-3/16, dt = 5e-5 s"],
                   "figV6_variant_gear.png", "smooth 20°: integrator")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
