"""Work-precision report: what accuracy costs in time, per integrator and time step.

Runs chute-sim (the CLI, so every number goes through the product) over a grid and measures,
each against a reference that does not share the method's error:
  1. binary collisions: restitution coefficient and contact time vs impact speed, clamped and
     unclamped, against data/collision_reference.csv (pure-Python RK4 at 1e-6 s);
  2. the paper's smooth-bed chute: energy-balance residual per simulated second (reference-free;
     the largest |E(t) - E(0)| relative to the energy in play at the same sample, i.e.
     dissipated + kinetic + elastic, as the simulator's guard, chute_data.energy_residual,
     divided by the simulated time),
     and the time-averaged kinetic energy, velocity and density profiles against the finest-dt
     run of the same method family, with the seed-to-seed spread as the noise floor;
  3. the cost of each (integrator, dt): wall seconds per simulated second of the chute and
     particle-steps per second, median over the seeds (repetitions) of the same run;
  4. the largest stable dt of each method, by bisection on the chute's landing phase (unstable:
     a guard stopped the run, or its energy residual, the same definition, exceeds 0.1).
Writes OUT/results.csv, OUT/results.h5, OUT/stability.csv, OUT/report.md and OUT/*.png.

usage: /usr/bin/python3 scripts/analysis/work_precision.py [--quick] [--out DIR] [--jobs N] [--binary PATH]
"""
import argparse
import csv
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import warnings

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import chute_data as cd  # noqa: E402  (the shared reader, and the energy residual's one definition)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "bench"))
import onset_scan  # noqa: E402  (the contact-onset scan, also section 10 of the benchmark)

warnings.filterwarnings("ignore", message="Mean of empty slice")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # scripts/analysis/ -> repo
# Part of every cache file's name (OUT/cache): raised whenever a cached statistic changes its
# definition, so that an older report's cache is not mixed in. 2: the energy residual against
# the energy in play (chute_data.energy_residual), was against the energy dissipated by the end.
CACHE_VERSION = 2
BINARY = os.environ.get("CHUTE_BIN") or os.path.join(ROOT, "build", "chute-sim")
PAPER = os.path.join(ROOT, "configs", "paper-smooth-20.yaml")
COLLISION = os.path.join(ROOT, "configs", "two-disc-collision.yaml")
INTEGRATORS = ["gear-3/16", "gear-3/20", "velocity-verlet", "verlet-exact-damping"]
FAMILY = {"gear-3/16": "gear", "gear-3/20": "gear", "velocity-verlet": "verlet", "verlet-exact-damping": "split"}

FULL = {
    "collision_dt": [5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3],
    "chute_dt": {
        # 1e-3 and 2e-3 s are the paper's step and its doubling: Gear and Verlet fail there, and
        # the report shows how (they cost little, since they fail early or run few steps)
        "gear-3/16": [2.5e-5, 5e-5, 1e-3, 2e-3],
        "gear-3/20": [5e-5],  # its reference is the Gear family's finest run, gear-3/16 at 2.5e-5 s
        "velocity-verlet": [5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3],
        "verlet-exact-damping": [1e-4, 2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3, 8e-3],
    },
    "seeds": [1, 2, 3, 4],
    "chute_end": 20.0,
    "window": (10.0, 20.0),
    "stability_end": 4.0,
    "bisection_steps": 5,
    "scene_sets": [],
}
QUICK = {
    "collision_dt": [1e-4, 1e-3],
    "chute_dt": {"gear-3/16": [5e-5], "velocity-verlet": [2e-4, 5e-4], "verlet-exact-damping": [5e-4, 1e-3]},
    "seeds": [1],
    "chute_end": 2.0,
    "window": (1.0, 2.0),
    "stability_end": 1.0,
    "bisection_steps": 1,
    "scene_sets": ["particles.count=100", "chute.length_R=25"],
}


def run(args, check=True):
    t0 = time.monotonic()
    p = subprocess.run([BINARY] + args, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if check and p.returncode not in (0, 3):
        raise RuntimeError(f"chute-sim {' '.join(args)} exited {p.returncode}:\n{p.stderr}")
    m = re.search(r"(\d+) steps in ([0-9.]+) s", p.stdout)
    loop_wall = float(m.group(2)) if m else wall
    return p.returncode, loop_wall


# ---------------------------------------------------------------------------------------------
# 1. binary collisions

def collision_reference():
    rows = []
    with open(os.path.join(ROOT, "data", "collision_reference.csv")) as f:
        for line in f:
            if line.startswith("#") or line.startswith("speed"):
                continue
            v, g, clamp, tc, e, _, _ = line.strip().split(",")
            rows.append((float(v), float(g), int(clamp), float(tc), float(e)))
    return rows


def measure_collision(tmp, integrator, dt, clamp, speed, gamma, t_ref):
    R = 10.0
    gap = 1e-3 * R
    csv_path = os.path.join(tmp, f"pair-{speed}.csv")
    with open(csv_path, "w") as f:
        f.write("x,y,vx,vy,omega,radius,mass\n")
        f.write(f"100.0,50.0,{0.5 * speed},0,0,{R},1.0\n{100.0 + 2 * R + gap},50.0,{-0.5 * speed},0,0,{R},1.0\n")
    out = os.path.join(tmp, f"c-{integrator.replace('/', '_')}-{dt}-{clamp}-{speed}.h5")
    end = gap / speed + 1.5 * t_ref
    run([
        "run", COLLISION, "--overwrite", "-o", out,
        "--set", f"initial.file={csv_path}", "--set", f"integration.integrator={integrator}",
        "--set", f"integration.dt={dt}", "--set", f"integration.end_time={end:.9g}",
        "--set", f"contact.gamma_N={gamma}", "--set", f"effects.clamp_normal_force={'true' if clamp else 'false'}",
        "--set", "output.trajectory_interval=1", "--set", "output.energy_interval=0",
    ])
    r = cd.Run(out)
    x = r.trajectory("position")[:, :, 0]
    vx = r.trajectory("velocity")[:, :, 0]
    t, length = r.traj_time, r.box_length
    os.remove(out)
    dx = x[:, 1] - x[:, 0]
    dx -= length * np.round(dx / length)
    overlap = 2 * R - np.abs(dx)
    inside = np.nonzero(overlap > 0)[0]
    if len(inside) == 0:
        return math.nan, math.nan
    a = inside[0]
    after = np.nonzero(overlap[a:] <= 0)[0]
    if len(after) == 0:
        return math.nan, 0.0
    b = a + after[0]
    t_in = t[a] - (t[a] - t[a - 1]) * overlap[a] / (overlap[a] - overlap[a - 1])
    t_out = t[b] - (t[b] - t[b - 1]) * overlap[b] / (overlap[b] - overlap[b - 1])
    return t_out - t_in, (vx[-1, 1] - vx[-1, 0]) / speed


def collision_errors(cfg, jobs, tmp):
    reference = [r for r in collision_reference() if r[1] == 2.0]  # gamma_N = 2: the pair rebounds
    tasks = [(i, dt, clamp, v, g, tc, e) for i in INTEGRATORS for dt in cfg["collision_dt"]
             for (v, g, clamp, tc, e) in reference]
    with ThreadPoolExecutor(jobs) as pool:
        results = list(pool.map(lambda k: (k, measure_collision(tmp, *k[:5], k[5])), tasks))
    errors = {}
    for (i, dt, clamp, v, g, tc, e), (tc_m, e_m) in results:
        key = (i, dt, clamp)
        err_e = abs(e_m - e) / e if not math.isnan(e_m) else math.inf
        err_t = abs(tc_m - tc) / tc if not math.isnan(tc_m) else math.inf
        worst = errors.setdefault(key, [0.0, 0.0])
        worst[0] = max(worst[0], err_e)
        worst[1] = max(worst[1], err_t)
    return errors


# ---------------------------------------------------------------------------------------------
# 2. chute statistics

def chute_run(cfg, tmp, integrator, dt, seed, clamp=False, end=None, frames=True):
    """integrator: a method's name, with "+resolved" for integration.contact_onset: resolved."""
    end = end if end is not None else cfg["chute_end"]
    integrator, _, onset = integrator.partition("+")
    out = os.path.join(tmp, f"chute-{integrator.replace('/', '_')}-{dt}-{seed}-{clamp}.h5")
    energy_every = max(1, int(round(0.01 / dt)))
    frame_every = max(1, int(round(0.1 / dt))) if frames else 0
    args = ["run", PAPER, "--overwrite", "-o", out,
            "--set", f"integration.integrator={integrator}", "--set", f"integration.dt={dt}",
            "--set", f"integration.end_time={end}", "--set", f"seed={seed}",
            "--set", f"integration.contact_onset={onset or 'sampled'}",
            "--set", f"effects.clamp_normal_force={'true' if clamp else 'false'}",
            "--set", f"output.energy_interval={energy_every}", "--set", f"output.trajectory_interval={frame_every}",
            "--set", "output.flush_interval=100000"]
    for s in cfg["scene_sets"]:
        args += ["--set", s]
    code, wall = run(args)
    return out, code, wall


def chute_statistics(path, window, bin_width):
    r = cd.Run(path)
    status = r.status
    t, T = r.E("kinetic_translational")
    stats = {"status": status, "t_end": float(t[-1]), "n": r.N, "steps": int(r.last_step),
             "residual_per_s": cd.max_energy_residual(r) / max(t[-1], 1e-300),
             "T_mean": float(np.mean(T[(t >= window[0]) & (t <= window[1])])) if t[-1] >= window[1] else math.nan}
    if len(r.traj_time) and status == "completed":
        sel = r.frames_between(window[0], window[1])
        y = r.trajectory("position", sel)[:, :, 1]
        vx = r.trajectory("velocity", sel)[:, :, 0]
        length = r.box_length
        # Fixed bins (the same for every run, so profiles compare bin by bin); discs above
        # the top edge (a gas blown up by an unstable step) fall outside the profile.
        edges = np.arange(0.0, 80 * bin_width + 0.5 * bin_width, bin_width)
        counts, _ = np.histogram(y.ravel(), edges)
        vsum, _ = np.histogram(y.ravel(), edges, weights=vx.ravel())
        stats["edges"] = edges
        stats["density"] = counts / (len(sel) * length * bin_width)  # discs per m^2
        with np.errstate(invalid="ignore"):
            stats["velocity"] = np.where(counts > 0, vsum / np.maximum(counts, 1), np.nan)
    return stats


def profile_distance(a, b, weights):
    """Relative L2 distance of two profiles on the same bins, weighted by where discs are."""
    ok = np.isfinite(a) & np.isfinite(b) & (weights > 0)
    if not np.any(ok):
        return math.nan
    return float(np.sqrt(np.sum(weights[ok] * (a[ok] - b[ok]) ** 2) / np.sum(weights[ok] * b[ok] ** 2)))


def chute_grid(cfg, jobs, tmp, log, cache):
    tasks = [(i, dt, seed) for i, dts in cfg["chute_dt"].items() for dt in dts for seed in cfg["seeds"]]
    tasks.sort(key=lambda k: k[1])  # the slow, fine runs first, so the pool ends together

    def one(k):
        # Each run's statistics are kept in OUT/cache, so an interrupted report resumes where it
        # stopped (delete the folder, or pass --fresh, to measure everything again).
        cached = os.path.join(cache, f"chute-{k[0].replace('/', '_')}-{k[1]:g}-{k[2]}-{cfg['chute_end']:g}-v{CACHE_VERSION}.npz")
        if os.path.exists(cached):
            with np.load(cached, allow_pickle=False) as z:
                s = {key: (z[key].item() if z[key].ndim == 0 else z[key]) for key in z.files}
            s["status"] = str(s["status"])
            log(f"  chute {k[0]:22s} dt={k[1]:<8g} seed={k[2]}  {s['status']:18s} (cached)")
            s["cached"] = True
            return k, s
        path, code, wall = chute_run(cfg, tmp, *k)
        s = chute_statistics(path, cfg["window"], 10.0)  # bins of R
        os.remove(path)
        s["wall"] = wall
        np.savez(cached, **s)
        log(f"  chute {k[0]:22s} dt={k[1]:<8g} seed={k[2]}  {s['status']:18s} {wall:7.1f} s wall")
        return k, s

    with ThreadPoolExecutor(jobs) as pool:
        return dict(pool.map(one, tasks))


def summarise_chute(cfg, runs):
    rows = {}
    for integrator, dts in cfg["chute_dt"].items():
        family = [(j, d) for j, ds in cfg["chute_dt"].items() if FAMILY[j] == FAMILY[integrator] for d in ds]
        ref_integrator, finest = min(family, key=lambda jd: jd[1])
        ref = [runs[(ref_integrator, finest, s)] for s in cfg["seeds"]]
        ref_ok = [r for r in ref if r["status"] == "completed"]
        ref_T = np.array([r["T_mean"] for r in ref_ok])
        ref_v = np.nanmean([r["velocity"] for r in ref_ok], axis=0) if ref_ok else None
        ref_rho = np.mean([r["density"] for r in ref_ok], axis=0) if ref_ok else None
        # noise floor: the spread between seeds of the finest run, as a standard error of a mean
        nseed = max(len(ref_ok), 1)
        noise_T = float(np.std(ref_T, ddof=1) / np.mean(ref_T) / math.sqrt(nseed)) if len(ref_T) > 1 else math.nan
        noise_v = float(np.mean([profile_distance(r["velocity"], ref_v, ref_rho) for r in ref_ok]) / math.sqrt(nseed)) if len(ref_ok) > 1 else math.nan
        noise_rho = float(np.mean([profile_distance(r["density"], ref_rho, ref_rho) for r in ref_ok]) / math.sqrt(nseed)) if len(ref_ok) > 1 else math.nan
        for dt in dts:
            group = [runs[(integrator, dt, s)] for s in cfg["seeds"]]
            ok = [g for g in group if g["status"] == "completed"]
            row = {"integrator": integrator, "dt": dt, "family_reference_dt": finest,
                   "family_reference": f"{ref_integrator} {finest:g}",
                   "stable_runs": len(ok), "runs": len(group),
                   "wall_per_sim_s": float(np.median([g["wall"] / g["t_end"] for g in group])),
                   "particle_steps_per_s": float(np.median([g["n"] * g["steps"] / g["wall"] for g in group])),
                   "noise_T": noise_T, "noise_velocity": noise_v, "noise_density": noise_rho}
            # Paired by seed: the same seed starts from the same lattice, so per-seed statistics
            # stay correlated across methods over these 20 s and the paired difference is far
            # more sensitive than the unpaired one.
            paired = [runs[(integrator, dt, s)]["T_mean"] / runs[(ref_integrator, finest, s)]["T_mean"] - 1
                      for s in cfg["seeds"]
                      if runs[(integrator, dt, s)]["status"] == "completed" and runs[(ref_integrator, finest, s)]["status"] == "completed"]
            overall = min(((j, d) for j, ds in cfg["chute_dt"].items() for d in ds), key=lambda jd: jd[1])
            paired_overall = [runs[(integrator, dt, s)]["T_mean"] / runs[(overall[0], overall[1], s)]["T_mean"] - 1
                              for s in cfg["seeds"]
                              if runs[(integrator, dt, s)]["status"] == "completed" and runs[(overall[0], overall[1], s)]["status"] == "completed"]
            for name, values in (("paired_dT", paired), ("paired_dT_overall", paired_overall)):
                if len(values) > 1:
                    row[name] = float(np.mean(values))
                    row[name + "_se"] = float(np.std(values, ddof=1) / math.sqrt(len(values)))
            row["overall_reference"] = f"{overall[0]} {overall[1]:g}"
            if ok and ref_ok:
                T = np.array([g["T_mean"] for g in ok])
                row["T_seed_mean"] = float(np.mean(T))
                row["err_T"] = float(abs(np.mean(T) - np.mean(ref_T)) / np.mean(ref_T))
                row["err_velocity"] = profile_distance(np.nanmean([g["velocity"] for g in ok], axis=0), ref_v, ref_rho)
                row["err_density"] = profile_distance(np.mean([g["density"] for g in ok], axis=0), ref_rho, ref_rho)
                row["residual_per_s"] = float(np.median([g["residual_per_s"] for g in ok]))
                row["velocity_profile"] = np.nanmean([g["velocity"] for g in ok], axis=0)
                row["density_profile"] = np.mean([g["density"] for g in ok], axis=0)
                row["edges"] = ok[0]["edges"]
            rows[(integrator, dt)] = row
    return rows


# ---------------------------------------------------------------------------------------------
# 4. stability limits

def unstable(cfg, tmp, integrator, dt, clamp):
    cached = os.path.join(cfg["cache"], f"stability-{integrator.replace('/', '_')}-{dt:.6g}-{clamp}-{cfg['stability_end']:g}-v{CACHE_VERSION}.txt")
    if os.path.exists(cached):
        code, residual = open(cached).read().split()
        code, residual = int(code), float(residual)
    else:
        path, code, _ = chute_run(cfg, tmp, integrator, dt, 1, clamp, end=cfg["stability_end"], frames=False)
        residual = cd.max_energy_residual(cd.Run(path))
        os.remove(path)
        with open(cached, "w") as f:
            f.write(f"{code} {residual!r}\n")
    # a guard tripped (exit 3), or the run created energy: a residual above 10 % of the energy in
    # play (chute_data.energy_residual; the guard's default limit, so mostly the guard's verdict)
    return code == 3 or residual > 0.1, code, residual


def bisect_limits(cfg, jobs, tmp, log):
    brackets = {  # (known stable, known unstable) from docs/model.md; refined geometrically
        ("gear-3/16", False): (5e-5, 1e-4), ("gear-3/20", False): (5e-5, 1e-4),
        ("gear-3/16", True): (5e-5, 1e-3),
        ("velocity-verlet", False): (5e-4, 1e-3), ("velocity-verlet", True): (5e-4, 4e-3),
        # integration.contact_onset resolved: the damping sees a predicted velocity (docs/model.md#contact-onset)
        ("velocity-verlet+resolved", False): (1e-4, 5e-4),
        ("verlet-exact-damping", False): (4e-3, 0.1), ("verlet-exact-damping", True): (4e-3, 0.1),
    }

    def refine(item):
        (integrator, clamp), (lo, hi) = item
        trail = []
        bad_hi, code_hi, res_hi = unstable(cfg, tmp, integrator, hi, clamp)
        trail.append((hi, bad_hi, code_hi, res_hi))
        if not bad_hi:
            return (integrator, clamp), (hi, math.nan, trail)
        for _ in range(cfg["bisection_steps"]):
            mid = math.sqrt(lo * hi)
            bad, code, res = unstable(cfg, tmp, integrator, mid, clamp)
            trail.append((mid, bad, code, res))
            if bad:
                hi = mid
            else:
                lo = mid
        log(f"  stability {integrator:22s} clamp={clamp!s:5s}  stable at {lo:.3g} s, unstable at {hi:.3g} s")
        return (integrator, clamp), (lo, hi, trail)

    with ThreadPoolExecutor(jobs) as pool:
        return dict(pool.map(refine, brackets.items()))


# ---------------------------------------------------------------------------------------------
# output

def plots(out, collisions, rows, limits, cfg):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"gear-3/16": "C0", "gear-3/20": "C1", "velocity-verlet": "C2", "verlet-exact-damping": "C3"}
    cost = {k: r["wall_per_sim_s"] for k, r in rows.items()}

    def cost_at(i, dt):  # cost per simulated second of the chute scales as 1/dt within a method
        known = [(d, c) for (j, d), c in cost.items() if j == i]
        if not known:
            return math.nan
        d0, c0 = min(known, key=lambda kc: abs(math.log(kc[0] / dt)))
        return c0 * d0 / dt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, clamp in zip(axes, (0, 1)):
        for i in INTEGRATORS:
            pts = sorted((cost_at(i, dt), collisions[(i, dt, clamp)][0], dt) for (j, dt, c) in collisions if j == i and c == clamp)
            pts = [p for p in pts if math.isfinite(p[0]) and p[1] > 0]
            if not pts:
                continue
            lim = limits.get((i, bool(clamp)))
            stable_dt = lim[0] if lim else math.inf
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], "-", color=colours[i], lw=1)
            ok = [p for p in pts if p[2] <= stable_dt]
            bad = [p for p in pts if p[2] > stable_dt]
            ax.loglog([p[0] for p in ok], [p[1] for p in ok], "o", color=colours[i], label=i)
            ax.loglog([p[0] for p in bad], [p[1] for p in bad], "o", mfc="none", color=colours[i])
            for c, e, dt in pts:
                ax.annotate(f"{dt:g}", (c, e), fontsize=6, alpha=0.7)
        ax.set_xlabel("wall seconds per simulated second (400-disc chute)")
        ax.set_ylabel("max relative error of the restitution coefficient")
        ax.set_title(f"binary collision, gamma_N = 2/s, {'clamped' if clamp else 'unclamped'}\n(hollow: dt beyond the method's measured stability limit on the chute;\ncost: the chute's at that dt)", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "work-precision-restitution.png"), dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (key, noise_key, label) in zip(axes, [("err_T", "noise_T", "time-mean kinetic energy"),
                                                  ("err_velocity", "noise_velocity", "velocity profile v_x(h)"),
                                                  ("residual_per_s", None, "energy-balance residual per simulated s")]):
        for i in INTEGRATORS:
            pts = sorted((r["wall_per_sim_s"], r.get(key, math.nan), dt) for (j, dt), r in rows.items() if j == i)
            pts = [p for p in pts if math.isfinite(p[1]) and p[1] > 0]
            if pts:
                ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", color=colours[i], label=i)
                for c, e, dt in pts:
                    ax.annotate(f"{dt:g}", (c, e), fontsize=6, alpha=0.7)
            blown = [(r["wall_per_sim_s"], dt) for (j, dt), r in rows.items() if j == i and r["stable_runs"] < r["runs"]]
            for c, dt in blown:  # a guard stopped the run: plotted on the top edge
                ax.plot([c], [1.0], "x", color=colours[i], transform=ax.get_xaxis_transform(), clip_on=False)
                ax.annotate(f"{dt:g} blew up", (c, 0.97), xycoords=("data", "axes fraction"), fontsize=6,
                            color=colours[i], ha="center", va="top")
            if noise_key:
                noise = [r[noise_key] for (j, _), r in rows.items() if j == i and math.isfinite(r.get(noise_key, math.nan))]
                if noise:
                    ax.axhline(noise[0], color=colours[i], ls="--", lw=0.8, alpha=0.6)
        ax.set_xlabel("wall seconds per simulated second")
        ax.set_ylabel("relative error vs finest dt of the family" if noise_key else "max |E(t) - E(0)| / E_in play(t) / t")
        ax.set_title(label + ("\n(dashed: seed-to-seed noise floor)" if noise_key else ""), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "work-precision-chute.png"), dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for i in INTEGRATORS:
        for (j, dt), r in sorted(rows.items()):
            if j != i or "velocity_profile" not in r:
                continue
            h = 0.5 * (r["edges"][1:] + r["edges"][:-1])
            ls = "-" if dt == r["family_reference_dt"] else ":"
            axes[0].plot(r["velocity_profile"], h, ls, color=colours[i], lw=1, label=f"{i} {dt:g}")
            axes[1].plot(r["density_profile"], h, ls, color=colours[i], lw=1, label=f"{i} {dt:g}")
    axes[0].set_xlabel("mean v_x / (m/s)")
    axes[1].set_xlabel("discs per m^2")
    for ax in axes:
        ax.set_ylabel("height h / m")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    fig.suptitle(f"time-averaged profiles over t in {cfg['window']} s, mean over seeds {cfg['seeds']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "profiles.png"), dpi=90)
    plt.close(fig)


def write_outputs(out, cfg, collisions, rows, limits, elapsed):
    fields = ["integrator", "dt", "gamma_N_dt", "collision_err_restitution", "collision_err_contact_time",
              "collision_err_restitution_clamped", "collision_err_contact_time_clamped",
              "stable_runs", "runs", "err_T", "noise_T", "paired_dT", "paired_dT_se", "paired_dT_overall",
              "paired_dT_overall_se", "err_velocity", "noise_velocity", "err_density",
              "noise_density", "residual_per_s", "wall_per_sim_s", "particle_steps_per_s", "family_reference_dt"]
    table = []
    for i in INTEGRATORS:
        dts = sorted(set(cfg["collision_dt"]) | set(cfg["chute_dt"].get(i, [])))
        for dt in dts:
            r = dict(rows.get((i, dt), {}))
            r.update({"integrator": i, "dt": dt, "gamma_N_dt": 1000 * dt})
            for clamp, suffix in ((0, ""), (1, "_clamped")):
                c = collisions.get((i, dt, clamp))
                if c:
                    r["collision_err_restitution" + suffix], r["collision_err_contact_time" + suffix] = c
            table.append(r)
    with open(os.path.join(out, "results.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in table:
            w.writerow({k: r.get(k, "") for k in fields})
    with h5py.File(os.path.join(out, "results.h5"), "w") as f:
        f.attrs["generated_by"] = "scripts/analysis/work_precision.py" + (" --quick" if cfg is QUICK else "")
        f.attrs["seeds"] = cfg["seeds"]
        f.attrs["window_s"] = cfg["window"]
        for k in fields:
            vals = [r.get(k, math.nan) for r in table]
            if k == "integrator":
                f.create_dataset(k, data=np.array(vals, dtype=h5py.string_dtype()))
            else:
                f.create_dataset(k, data=np.array([v if v != "" else math.nan for v in vals], dtype=float))
    with open(os.path.join(out, "stability.csv"), "w") as f:
        f.write("integrator,clamp,largest_stable_dt,smallest_unstable_dt,gamma_N_dt_stable,trail(dt:unstable:exit:residual)\n")
        for (i, clamp), (lo, hi, trail) in sorted(limits.items()):
            t = " ".join(f"{d:.3g}:{int(b)}:{c}:{r:.2g}" for d, b, c, r in trail)
            f.write(f"{i},{clamp},{lo:.4g},{hi:.4g},{1000 * lo:.3g},{t}\n")

    def fmt(x, pct=True):
        if x == "" or x is None or (isinstance(x, float) and not math.isfinite(x)):
            return "—"
        return f"{100 * x:.3g} %" if pct else f"{x:.3g}"

    def pm(r, key):
        if key not in r:
            return "—"
        return f"{100 * r[key]:+.1f} ± {100 * r[key + '_se']:.1f} %"

    reused = (f" ({cfg['reused']} of {cfg['total_runs']} chute runs reused from an earlier run's cache, so this "
              f"time is not the grid's)" if cfg.get("reused") else "")
    lines = [f"Generated by `scripts/experiments/work-precision.sh{' --quick' if cfg is QUICK else ''}` in {elapsed / 60:.1f} min "
             f"on {os.cpu_count()} cores{reused}; seeds {cfg['seeds']}, chute runs of {cfg['chute_end']} s, statistics over "
             f"t in {cfg['window']} s. Costs are medians over the seeds, two runs at a time.", "",
             "Errors of the chute statistics are relative to the finest-dt run of the same family (Gear: gear-3/16 at its "
             "finest dt). `noise` is the seed-to-seed standard error of that reference: an error below it means nothing.", "",
             "`T paired` is the mean over seeds of T(seed) / T_ref(seed) - 1, ± its standard error: the same seed starts from "
             "the same lattice, so it resolves biases far below the unpaired noise. `T paired (finest)` does the same against "
             "the finest run of all methods.", "",
             "`residual / s` is the energy-balance residual, the largest |E(t) - E(0)| over the run relative to the energy in "
             "play at the same sample (dissipated + kinetic + elastic: the simulator's guard's definition, "
             "`chute_data.energy_residual`), divided by the simulated time; median over the stable seeds.", "",
             "| integrator | dt / s | γ_N dt | restitution err | contact-time err | restitution err (clamped) | stable chute runs | T err | T noise | T paired | T paired (finest) | v(h) err | v(h) noise | ρ(h) err | residual / s | wall s per sim s | particle-steps/s |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in table:
        lines.append(f"| {r['integrator']} | {r['dt']:g} | {r['gamma_N_dt']:g} | {fmt(r.get('collision_err_restitution'))} | "
                     f"{fmt(r.get('collision_err_contact_time'))} | {fmt(r.get('collision_err_restitution_clamped'))} | "
                     f"{r.get('stable_runs', '—')}/{r.get('runs', '—')} | {fmt(r.get('err_T'))} | {fmt(r.get('noise_T'))} | "
                     f"{pm(r, 'paired_dT')} | {pm(r, 'paired_dT_overall')} | "
                     f"{fmt(r.get('err_velocity'))} | {fmt(r.get('noise_velocity'))} | {fmt(r.get('err_density'))} | "
                     f"{fmt(r.get('residual_per_s'))} | {fmt(r.get('wall_per_sim_s'), False)} | {fmt(r.get('particle_steps_per_s'), False)} |")
    lines += ["", "The paper's claim, \"when doubling the time step we got exactly the same results\": each pair "
              "(dt, 2 dt) of the grid, difference of the seed-mean time-averaged kinetic energy, against the noise "
              "floor (standard error of the difference of two seed means).", "",
              "| integrator | dt / s | 2 dt / s | stable runs at 2 dt | ΔT / T | noise |", "| --- | --- | --- | --- | --- | --- |"]
    for (i, dt), r in sorted(rows.items()):
        r2 = rows.get((i, 2 * dt))
        if r2 is None:
            continue
        if r.get("T_seed_mean") and r2.get("T_seed_mean"):
            d = abs(r2["T_seed_mean"] - r["T_seed_mean"]) / r["T_seed_mean"]
            noise = math.sqrt(2) * r["noise_T"] if math.isfinite(r["noise_T"]) else math.nan
            lines.append(f"| {i} | {dt:g} | {2 * dt:g} | {r2['stable_runs']}/{r2['runs']} | {fmt(d)} | {fmt(noise)} |")
        else:
            lines.append(f"| {i} | {dt:g} | {2 * dt:g} | {r2['stable_runs']}/{r2['runs']} | — | — |")
    lines += ["", "| integrator | clamp | largest stable dt / s | smallest unstable dt / s | γ_N dt at the limit |", "| --- | --- | --- | --- | --- |"]
    for (i, clamp), (lo, hi, _) in sorted(limits.items()):
        lines.append(f"| {i} | {'yes' if clamp else 'no'} | {lo:.3g} | {hi:.3g} | {1000 * lo:.3g} |")
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return table


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a smoke test of the whole pipeline (under a minute)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "work-precision"))
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--fresh", action="store_true", help="ignore the cached runs of an earlier report")
    ap.add_argument("--binary", default=BINARY, help="the chute-sim executable (default: $CHUTE_BIN, else build/chute-sim)")
    a = ap.parse_args()
    globals()["BINARY"] = os.path.abspath(a.binary)
    cfg = QUICK if a.quick else FULL
    os.makedirs(a.out, exist_ok=True)
    t0 = time.monotonic()

    def log(msg):
        print(f"[{time.monotonic() - t0:6.0f} s] {msg}", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        log("binary collisions against data/collision_reference.csv")
        collisions = collision_errors(cfg, a.jobs, tmp)
        log("chute grid")
        cache = os.path.join(a.out, "cache")
        if a.fresh and os.path.isdir(cache):
            for name in os.listdir(cache):
                os.remove(os.path.join(cache, name))
        os.makedirs(cache, exist_ok=True)
        cfg["cache"] = cache
        runs = chute_grid(cfg, a.jobs, tmp, log, cache)
        rows = summarise_chute(cfg, runs)
        log("stability limits by bisection")
        limits = bisect_limits(cfg, a.jobs, tmp, log)
        log("contact-onset scan (bench/onset_scan.py)")
        onset = onset_scan.scan(BINARY, a.out, quick=a.quick, jobs=a.jobs)
    elapsed = time.monotonic() - t0
    cfg["reused"] = sum(1 for r in runs.values() if r.get("cached"))
    cfg["total_runs"] = len(runs)
    write_outputs(a.out, cfg, collisions, rows, limits, elapsed)
    with open(os.path.join(a.out, "report.md"), "a") as f:
        f.write("\n## Contact onset: restitution error against dt and the touch's phase\n\n" +
                onset_scan.table(*onset) + "\n")
    onset_scan.figure(*onset, os.path.join(a.out, "onset-scan.png"))
    plots(a.out, collisions, rows, limits, cfg)
    log(f"done: {a.out}/report.md, results.csv, results.h5, stability.csv, *.png")
    print(open(os.path.join(a.out, "report.md")).read())
    return check_outputs(a.out, cfg, rows, limits)


def check_outputs(out, cfg, rows, limits):
    """Exit status of the run: every output present and filled, and the one physical fact the
    pipeline rests on (the split method is stable at the paper's dt) holds."""
    problems = []
    for name in ["report.md", "results.csv", "results.h5", "stability.csv", "work-precision-restitution.png",
                 "work-precision-chute.png", "profiles.png", "onset-scan.png", "onset.csv"]:
        if not os.path.getsize(os.path.join(out, name)) > 0:
            problems.append(f"{name} is empty")
    for (i, dt), r in rows.items():
        if not math.isfinite(r["wall_per_sim_s"]) or r["wall_per_sim_s"] <= 0:
            problems.append(f"no cost measured for {i} at {dt}")
    split = rows.get(("verlet-exact-damping", 1e-3))
    if split is None or split["stable_runs"] != split["runs"]:
        problems.append("verlet-exact-damping was not stable at the paper's dt = 1e-3 s")
    if len(limits) != 8:
        problems.append(f"stability limits for {len(limits)} of 8 (integrator, clamp) pairs")
    for p in problems:
        print("work-precision: FAIL:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
