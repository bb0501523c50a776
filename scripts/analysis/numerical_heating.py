#!/usr/bin/python3
"""Numerical heating: what an explicit integrator near its stability limit does to the paper's
literal law, against what the paper's energy curve would need.

Usage: /usr/bin/python3 scripts/analysis/numerical_heating.py HEAT READINGS
  HEAT      the folder of configs/sweeps/numerical-heating.yaml (HEAT/runs/<method>/seed<k>.h5)
  READINGS  the readings sweep's folder (READINGS/runs/{written,clamped}/smooth-20/seed<k>.h5):
            the split method's literal law and its clamped reading, the references.
Writes HEAT/heating.md (a table) and HEAT/heating.png (T per disc against t).

Definitions, per run:
  created energy  E(t) - E(0) of /observables/energy/total (T + T_r + E_el + U + dissipated):
                  zero for an exact integration, so what the integrator made (positive) or
                  lost (negative); per disc and per second of the run as it ran.
  T per disc      translational kinetic energy / N at 10, 30 and 40 s (NaN after a stop).
  dissipated / created  the dissipated energy (normal + tangential) at the end over the created
                  energy: near 1 when the integrator's excess is burnt by the damping as it is made.
  needed          the clamped reading's T per disc at 40 s minus the literal's, over 40 s: the
                  least power per disc an integrator must add to lift the literal packing onto
                  the clamped flow's energy curve (it also has to outpace the glue's extra
                  dissipation, so the real need is larger).
"""
import glob
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import chute_data as cd  # noqa: E402

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TIMES = (10.0, 30.0, 40.0)


def per_disc(run, t):
    """T per disc at t; a series whose last sample falls within one sample of t is read there
    (a step that does not divide 0.01 s ends the series just short of the end time)."""
    tt, _ = run.E("kinetic_translational")
    if len(tt) > 1 and 0 < t - tt[-1] <= tt[-1] - tt[-2] + 1e-9:
        t = tt[-1]
    return run.energy_at("kinetic_translational", t) / run.N


def created(run):
    t, E = run.E("total")
    if len(t) < 2:
        return np.nan, np.nan
    return float(E[-1] - E[0]), float(t[-1])


def method_key(name):
    kind, _, dt = name.partition("-")
    return kind, float(dt)


def main(argv):
    if len(argv) != 3:
        print(__doc__)
        return 1
    heat, readings = argv[1], argv[2]
    methods = {}
    for d in sorted(glob.glob(os.path.join(heat, "runs", "*"))):
        runs = [cd.load(p) for p in sorted(glob.glob(os.path.join(d, "seed*.h5")))]
        runs = [r for r in runs if r is not None]
        if runs:
            methods[os.path.basename(d)] = runs
    refs = {}
    for name in ("written", "clamped"):
        runs = [cd.load(p) for p in sorted(glob.glob(os.path.join(readings, "runs", name, "smooth-20", "seed*.h5")))]
        refs[name] = [r for r in runs if r is not None]

    def median_at(runs, t):
        v = [per_disc(r, t) for r in runs]
        v = [x for x in v if np.isfinite(x)]
        return float(np.median(v)) if v else np.nan

    need = np.nan
    if refs["written"] and refs["clamped"]:
        need = (median_at(refs["clamped"], 40.0) - median_at(refs["written"], 40.0)) / 40.0
    rows = []
    for name in sorted(methods, key=method_key):
        runs = methods[name]
        kind, dt = method_key(name)
        made = [created(r) for r in runs]
        burnt = [(r.E("dissipated_normal")[1][-1] + r.E("dissipated_tangential")[1][-1]) / c
                 for (c, _), r in zip(made, runs) if np.isfinite(c) and c > 0]
        power = [c / (r.N * te) for (c, te), r in zip(made, runs) if np.isfinite(c) and te > 0]
        stopped = [r.end_time for r in runs if r.status not in ("completed", "steady_state")]
        kinks = [r.kink_time for r in runs if r.kink_detected]
        rows.append(dict(method=name, kind=kind, dt=dt, seeds=len(runs),
                         T=[median_at(runs, t) for t in TIMES],
                         power=float(np.median(power)) if power else np.nan,
                         burnt=float(np.median(burnt)) if burnt else np.nan,
                         residual=float(np.nanmax([cd.max_energy_residual(r) for r in runs])),
                         stopped=stopped, kinks=kinks,
                         status=", ".join(sorted({r.status for r in runs}))))
    ref_rows = [(f"split method, {n} (readings sweep, 8 seeds)", [median_at(refs[n], t) for t in TIMES]) for n in refs
                if refs[n]]

    fmt = lambda x: "—" if not np.isfinite(x) else f"{x:.3g}"
    lines = [f"Numerical heating of the literal law, smooth bed 20°, N = 400 (`{os.path.abspath(heat)}`).", "",
             "| method | dt (s) | γ_N dt | seeds | T per disc at 10 / 30 / 40 s (J, median) | energy created per disc per s (W, median) | dissipated / created at the end | largest residual | stopped early | paper-like kinks | status |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        st = ", ".join(f"{t:.1f} s" for t in r["stopped"]) or "—"
        lines.append(f"| {r['kind']} | {r['dt']:.3g} | {1000 * r['dt']:.3g} | {r['seeds']} | "
                     f"{' / '.join(fmt(x) for x in r['T'])} | {fmt(r['power'])} | {fmt(r['burnt'])} | {fmt(r['residual'])} | {st} | "
                     f"{len(r['kinks'])}/{r['seeds']} | {r['status']} |")
    for name, T in ref_rows:
        lines.append(f"| {name} | 1e-3 | 1 | 8 | {' / '.join(fmt(x) for x in T)} | 0 (exact relaxation) | — | — | — | — | — |")
    lines += ["", f"Needed: the clamped reading's T per disc at 40 s over the literal's, per 40 s: "
              f"**{fmt(need)} W per disc**, a lower bound (the definitions are in the docstring of "
              "`scripts/analysis/numerical_heating.py`)."]
    with open(os.path.join(heat, "heating.md"), "w") as f:
        f.write("\n".join(lines) + "\n")

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, kind in zip(axes, ("gear", "verlet")):
        sel = [n for n in sorted(methods, key=method_key) if method_key(n)[0] == kind]
        cmap = plt.get_cmap("viridis")
        for k, name in enumerate(sel):
            t, v = methods[name][0].E("kinetic_translational")
            ax.semilogy(t, np.maximum(v / methods[name][0].N, 1e-6), color=cmap(k / max(len(sel) - 1, 1)),
                        lw=1, label=f"dt = {method_key(name)[1]:.3g} s (seed 1)")
        for name, style in (("written", "k-"), ("clamped", "r-")):
            if refs[name]:
                t, v = refs[name][0].E("kinetic_translational")
                m = t <= (40 if kind == "gear" else 150)
                ax.semilogy(t[m], np.maximum(v[m] / refs[name][0].N, 1e-6), style, lw=1.5,
                            label=f"split, {'literal' if name == 'written' else 'clamped'} (seed 1)")
        ax.set_xlabel("t (s)")
        ax.set_title({"gear": "gear-3/16 near its limit 5.95e-5 s", "verlet": "velocity-verlet near its limit 7.2e-4 s"}[kind])
        ax.legend(fontsize=7)
    axes[0].set_ylabel("T per disc (J)")
    axes[0].set_ylim(bottom=0.1)
    fig.tight_layout()
    fig.savefig(os.path.join(heat, "heating.png"), dpi=110)
    plt.close(fig)
    print("wrote", os.path.join(heat, "heating.md"), "and heating.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
