#!/usr/bin/python3
"""The contact-onset scan: a head-on collision's restitution error against dt, the touch placed at
16 phases inside a step, for every integrator, with integration.contact_onset sampled and resolved.

The pair: linear law k_N = 1e5 N/m, gamma_N = 100 1/s, two 1 kg discs of R = 10 m at 1 m/s
(M_eff = 0.5 kg): a damped oscillator, e = exp(-(gamma_N/2) pi / w_d), w_d = sqrt(k_N/M_eff -
gamma_N^2/4), t_c = pi / w_d = 7.07 ms. The touch falls (3 + phase) steps after the start
(gap = (3 + phase) dt v). Every run is `chute-sim run configs/two-disc-collision.yaml` with
--set; the restitution is -(v_2 - v_1)_after / (v_2 - v_1)_before from the run's last frame.

  /usr/bin/python3 bench/onset_scan.py [--out DIR] [--quick] [--figure docs/figures/onset-scan.png]
Prints a markdown table; writes onset.csv (and the figure) in --out (default /tmp/chute-onset).
Run by scripts/benchmark.sh as its last section.
"""
import argparse
import csv
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import h5py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "configs", "two-disc-collision.yaml")
K_N, GAMMA_N, M_EFF, RADIUS, SPEED = 1e5, 100.0, 0.5, 10.0, 1.0
W_D = math.sqrt(K_N / M_EFF - 0.25 * GAMMA_N ** 2)
T_C = math.pi / W_D
E_EXACT = math.exp(-0.5 * GAMMA_N * T_C)
INTEGRATORS = ["velocity-verlet", "gear-3/16", "gear-3/20", "verlet-exact-damping"]
ONSETS = ["sampled", "resolved"]


def restitution(binary, tmp, integrator, onset, steps_per_contact, phase):
    dt = T_C / steps_per_contact
    gap = (3.0 + phase) * dt * SPEED
    tag = f"{integrator.replace('/', '_')}-{onset}-{steps_per_contact}-{phase:.4f}"
    start = os.path.join(tmp, f"{tag}.csv")
    with open(start, "w") as f:
        f.write("x,y,vx,vy,omega,radius,mass\n")
        f.write(f"100.0,50.0,{0.5 * SPEED!r},0,0,{RADIUS},1.0\n{100.0 + 2 * RADIUS + gap!r},50.0,{-0.5 * SPEED!r},0,0,{RADIUS},1.0\n")
    steps = int(math.ceil((gap / SPEED + 2.0 * T_C) / dt))
    out = os.path.join(tmp, f"{tag}.h5")
    cmd = [binary, "run", SCENE, "--overwrite", "--quiet", "-o", out,
           "--set", f"initial.file={start}", "--set", "contact.normal_law=linear",
           "--set", f"contact.k_N={K_N!r}", "--set", f"contact.gamma_N={GAMMA_N!r}",
           "--set", f"integration.integrator={integrator}", "--set", f"integration.dt={dt!r}",
           "--set", f"integration.steps={steps}", "--set", f"integration.contact_onset={onset}",
           "--set", "output.energy_interval=0", "--set", f"output.trajectory_interval={steps}"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"onset scan: {' '.join(cmd)} exited {res.returncode}:\n{res.stderr[-2000:]}")
    with h5py.File(out, "r") as f:
        v = f["particles/flow/velocity/value"][-1]
    os.remove(out)
    os.remove(start)
    e = (v[1, 0] - v[0, 0]) / SPEED
    return abs(e - E_EXACT) / E_EXACT


def scan(binary, out, quick=False, jobs=2):
    steps_per_contact = [250, 1000] if quick else [125, 250, 500, 1000, 2000, 4000]
    phases = [(k + 0.5) / (4 if quick else 16) for k in range(4 if quick else 16)]
    tasks = [(i, o, n, p) for i in INTEGRATORS for o in ONSETS for n in steps_per_contact for p in phases
             if not (i == "verlet-exact-damping" and o == "resolved")]
    tmp = os.path.join(out, "onset-runs")
    os.makedirs(tmp, exist_ok=True)
    with ThreadPoolExecutor(jobs) as pool:
        errors = list(pool.map(lambda t: restitution(binary, tmp, *t), tasks))
    rows = {}
    for (i, o, n, p), err in zip(tasks, errors):
        rows.setdefault((i, o, n), []).append(err)
    with open(os.path.join(out, "onset.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["integrator", "contact_onset", "steps_per_contact", "dt", "phase", "restitution_rel_error"])
        for (i, o, n, p), err in zip(tasks, errors):
            w.writerow([i, o, n, T_C / n, p, err])
    return steps_per_contact, rows


def slope(rows, key_of, ns):
    """Observed order from the largest error over the phases at the two finest dt."""
    a, b = max(rows[key_of(ns[-2])]), max(rows[key_of(ns[-1])])
    return math.log(a / b) / math.log(ns[-1] / ns[-2]) if a > 0 and b > 0 else float("nan")


def table(ns, rows):
    L = [f"Head-on pair, linear law k_N = {K_N:g} N/m, gamma_N = {GAMMA_N:g} 1/s, M_eff = {M_EFF} kg: "
         f"t_c = {T_C * 1e3:.3f} ms, e = {E_EXACT:.6f}. Relative restitution error, smallest .. largest over "
         f"{len(next(iter(rows.values())))} touch phases inside a step; order from the largest errors at the two "
         f"finest dt.\n",
         "| integrator | contact_onset | " + " | ".join(f"dt = t_c/{n}" for n in ns) + " | order |",
         "|---|---|" + "---|" * len(ns) + "---|"]
    for i in INTEGRATORS:
        for o in ONSETS:
            if (i, o, ns[0]) not in rows:
                continue
            cells = [f"{min(rows[(i, o, n)]):.1e} .. {max(rows[(i, o, n)]):.1e}" for n in ns]
            L.append(f"| {i} | {o} | " + " | ".join(cells) + f" | {slope(rows, lambda n: (i, o, n), ns):.2f} |")
    return "\n".join(L)


def figure(ns, rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    groups = [("velocity-verlet", "velocity Verlet"), ("gear-3/16", "Gear 3/16 (3/20 alike)"),
              ("verlet-exact-damping", "split (exact damping), sampled only")]
    dts = [T_C / n for n in ns]
    for ax, (i, title) in zip(axes, groups):
        for o, colour in (("sampled", "tab:red"), ("resolved", "tab:blue")):
            if (i, o, ns[0]) not in rows:
                continue
            lo = [min(rows[(i, o, n)]) for n in ns]
            hi = [max(rows[(i, o, n)]) for n in ns]
            ax.fill_between(dts, lo, hi, color=colour, alpha=0.25)
            ax.loglog(dts, hi, "o-", color=colour, label=f"{o}: largest over the phases (band: all)")
        ref = [max(rows[(i, "sampled", ns[-1])]) * (dt / dts[-1]) for dt in dts]
        ax.loglog(dts, ref, ":", color="grey", label="slope 1")
        if (i, "resolved", ns[-1]) in rows:
            ref2 = [max(rows[(i, "resolved", ns[-1])]) * (dt / dts[-1]) ** 2 for dt in dts]
            ax.loglog(dts, ref2, "--", color="grey", label="slope 2")
        ax.set_title(title)
        ax.set_xlabel("dt / s")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("relative restitution error")
    fig.suptitle(f"Contact onset: head-on pair, k_N = 1e5, gamma_N = 100, t_c = {T_C * 1e3:.2f} ms "
                 "(bench/onset_scan.py)")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=90)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="/tmp/chute-onset")
    ap.add_argument("--quick", action="store_true", help="2 steps, 4 phases")
    ap.add_argument("--figure", default="", help="where to write the plot (default: OUT/onset-scan.png)")
    ap.add_argument("--chute-sim", default=os.environ.get("CHUTE_BIN") or os.path.join(ROOT, "build", "chute-sim"))
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    ns, rows = scan(a.chute_sim, a.out, a.quick)
    figure(ns, rows, a.figure or os.path.join(a.out, "onset-scan.png"))
    print(table(ns, rows))


if __name__ == "__main__":
    sys.exit(main())
