#!/usr/bin/python3
"""One summary row per chute-sim output file.

Usage: /usr/bin/python3 scripts/tools/summarize.py FILE.h5 [FILE.h5 ...] -o DIR
  Works on any chute-sim outputs (observables that a scene turned off give NaN). Writes
  DIR/summary.csv, DIR/summary.h5 (one dataset per column in group /summary) and, when the files
  span more than one angle, DIR/velocity_vs_angle.png: the mean flow velocity vs angle, one line
  per bed type, median over seeds with min-max error bars. Unreadable files and runs that stopped
  early (numerical_failure, exit 3) keep their row, with their status.
  Exit 2 (nothing written) when a named file does not exist; exit 1 when a file is unreadable
  (its row is kept, marked unreadable). For a sweep, `scripts/sweep gather` writes the summary
  with each task's exit code, failure message and wall time (docs/guide/sweeps.md).
Columns:
  file, bed, angle_deg, seed, N, dt, integrator, status, last_step, end_time_s,
  mean_vx   mean v_x (m/s, negative = downhill) over all discs and all trajectory frames in the
            last 20 % of the simulated time,
  T_10s, T_30s, T_60s   translational kinetic energy (J) at 10/30/60 s (NaN when not reached),
  T_end     translational kinetic energy at the last energy sample,
  steady_reached, steady_time_s, kink_detected, kink_step, kink_time_s,
  h95_m     height below which 95 % of the disc centres lie, last frame (m above y = 0),
  h50_m     median centre height, last frame,
  max_energy_residual   max over the energy samples of |E(t) - E(0)| / E_play(t): E = total
            energy, E(0) its first sample, relative to the energy in play at the same sample,
            E_play = dissipated (normal + tangential) + kinetic (translational + rotational) +
            elastic; the simulator's own accuracy meter (guards.max_energy_residual).
            Computed by chute_data.max_energy_residual (scripts/analysis/chute_data.py), the
            one definition every script uses.
"""
import argparse
import csv
import os
import sys
import warnings

import numpy as np

# the shared reader, scripts/analysis/chute_data.py
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "analysis"))
import chute_data as cd  # noqa: E402

warnings.simplefilter("ignore", RuntimeWarning)

COLS = ["file", "bed", "angle_deg", "seed", "N", "dt", "integrator", "status", "last_step",
        "end_time_s", "mean_vx", "T_10s", "T_30s", "T_60s", "T_end", "steady_reached",
        "steady_time_s", "kink_detected", "kink_step", "kink_time_s", "h95_m", "h50_m",
        "max_energy_residual"]


def row_of(path):
    r = cd.load(path)
    row = {c: np.nan for c in COLS}
    row["file"] = path
    if r is None:
        row.update(bed="", status="unreadable", integrator="", seed=-1, N=0, last_step=-1,
                   steady_reached=False, kink_detected=False, kink_step=-1)
        return row
    row.update(bed=r.scene("bed.type", "") or "", angle_deg=r.angle,
               seed=r.seed if r.seed is not None else -1,
               integrator=str(r.params.get("integrator", "")), status=r.status,
               last_step=int(r.last_step))
    row.update(cd.observables(r))   # the shared definitions (scripts/analysis/chute_data.py)
    return row


def plot_velocity_vs_angle(points, path, note="", window=0.2):
    """The mean flow velocity against the angle, one line per group: median over the group's
    runs at each angle (its seeds), bars from the smallest to the largest. `points`: dicts with
    group (a label), angle_deg, mean_vx, ok (completed or steady_state), end_time_s. Failed or
    stopped runs are left out and counted in the title."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    nfail = sum(1 for p in points if not p["ok"])
    for k, group in enumerate(sorted({p["group"] for p in points})):
        sel = [p for p in points if p["group"] == group and p["ok"] and np.isfinite(p["mean_vx"])
               and np.isfinite(p["angle_deg"])]
        xs, med, lo, hi, ns = [], [], [], [], []
        for a in sorted({p["angle_deg"] for p in sel}):
            v = [p["mean_vx"] for p in sel if p["angle_deg"] == a]
            xs.append(a); med.append(np.median(v)); lo.append(np.min(v)); hi.append(np.max(v))
            ns.append(len(v))
        if xs:
            med, lo, hi = map(np.array, (med, lo, hi))
            ax.errorbar(xs, med, yerr=[med - lo, hi - med], marker="o", capsize=3, color=f"C{k % 10}",
                        label=f"{group or 'all runs'} (n per angle: {','.join(map(str, ns))})")
    ax.set_xlabel("inclination angle [deg]")
    ax.set_ylabel(f"mean v_x, last {100 * float(window):g} % of the run [m/s]")
    ends = sorted({round(p["end_time_s"], 1) for p in points if np.isfinite(p["end_time_s"])})
    ax.set_title("Mean flow velocity vs angle; median over seeds, bars: min-max over seeds\n"
                 f"(completed runs only; {nfail} failed/stopped runs left out; end times {ends} s){note}",
                 fontsize=8)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot(rows, path):
    plot_velocity_vs_angle([{"group": f"{r['bed'] or '?'} bed", "angle_deg": r["angle_deg"],
                             "mean_vx": r["mean_vx"], "end_time_s": r["end_time_s"],
                             "ok": r["status"] in ("completed", "steady_state")} for r in rows], path)
    print("wrote", path)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+")
    ap.add_argument("-o", "--out", required=True, help="output directory")
    a = ap.parse_args(argv[1:])
    missing = [p for p in a.files if not os.path.isfile(p)]
    if missing:
        print(f"summarize.py: no such file: {', '.join(missing)} (nothing written)", file=sys.stderr)
        return 2
    os.makedirs(a.out, exist_ok=True)
    rows = [row_of(p) for p in sorted(a.files)]
    with open(os.path.join(a.out, "summary.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    import h5py
    with h5py.File(os.path.join(a.out, "summary.h5"), "w") as f:
        g = f.create_group("summary")
        g.attrs["description"] = "one row per chute-sim output; see scripts/tools/summarize.py"
        for c in COLS:
            vals = [r[c] for r in rows]
            if c in ("file", "bed", "integrator", "status"):
                g.create_dataset(c, data=np.array([str(v) for v in vals], dtype=h5py.string_dtype()))
            elif c in ("steady_reached", "kink_detected"):
                g.create_dataset(c, data=np.array(vals, dtype=bool))
            elif c in ("seed", "N", "last_step", "kink_step"):
                g.create_dataset(c, data=np.array(vals, dtype=np.int64))
            else:
                g.create_dataset(c, data=np.array(vals, dtype=float))
    nbad = sum(r['status'] not in ('completed', 'steady_state') for r in rows)
    print(f"wrote {a.out}/summary.csv and summary.h5 ({len(rows)} rows; {nbad} not completed)")
    if len({r["angle_deg"] for r in rows if np.isfinite(r["angle_deg"])}) > 1:
        plot(rows, os.path.join(a.out, "velocity_vs_angle.png"))
    unreadable = [r["file"] for r in rows if r["status"] == "unreadable"]
    if unreadable:
        print(f"summarize.py: {len(unreadable)} unreadable: {', '.join(unreadable)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
