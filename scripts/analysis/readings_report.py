#!/usr/bin/python3
"""Writes docs/reports/paper-readings-results.md and docs/figures/readings/ from the outputs of
scripts/experiments/paper-readings.sh.

Usage: /usr/bin/python3 scripts/analysis/readings_report.py OUT --best READING
           [--runs-seconds S] [--total-seconds S] [--command CMD] [--docs DOCS]
  OUT   the readings folder (readings.md, readings.csv, readings_seeds.csv from
        paper_claims.py --readings; views/<reading>/figures/ from paper_figures.py;
        heating/heating.md and heating.png from numerical_heating.py)
  DOCS  the docs folder (default docs/)
The report holds the ranked table, each claim's best reading, the main effects of the
fractional design (per damping form: the mean number of claims a seed passes with a choice
read the other way, minus without it), the numerical-heating table, and figures 3-17 of the
literal reading (`written`) beside the best reading's.
"""
import argparse
import csv
import datetime
import glob
import json
import os
import shutil
import sys

import numpy as np

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FACTORS = ("gM", "start2", "capE", "levR", "bedFree", "bedInf", "R20")
DAMPING = ("written", "clamped", "closing")
FIGURES = ("fig03_smooth_energy", "fig04_smooth_snapshot_90s", "fig05_smooth_area_fraction_90s",
           "fig06_smooth_velocity_x_90s", "fig07_smooth_cluster_density_90s", "fig08_smooth_snapshot_110s",
           "fig09_smooth_area_fraction_110s", "fig10_smooth_velocity_x_110s", "fig11_smooth_cluster_density_110s",
           "fig12_rough_energy", "fig13_rough_snapshot_80s", "fig14_rough_area_fraction_80s",
           "fig15_rough_velocity_x_80s", "fig16_rough_cluster_density_80s", "fig17_steady_energy")


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def records_span(folder):
    """(runs, seconds from the first attempt's start to the last one's end, summed wall seconds)
    over FOLDER/records/**/*.json (scripts/sweep's task records), however the runs were started."""
    starts, ends, wall = [], [], 0.0
    for path in glob.glob(os.path.join(folder, "records", "**", "*.json"), recursive=True):
        for a in json.load(open(path)).get("attempts", []):
            if a.get("start") and a.get("end"):
                starts.append(datetime.datetime.fromisoformat(a["start"]))
                ends.append(datetime.datetime.fromisoformat(a["end"]))
                wall += float(a.get("wall_s", 0.0))
    if not starts:
        return 0, 0.0, 0.0
    return len(starts), (max(ends) - min(starts)).total_seconds(), wall


def main_effects(seed_rows):
    """{damping: {factor: (effect, n_with, n_without)}} over the fraction's readings."""
    out = {}
    for d in DAMPING:
        rows = [r for r in seed_rows if r["reading"].split("+")[0] == d
                and all(t in FACTORS for t in r["reading"].split("+")[1:])]
        eff = {}
        for f in FACTORS:
            with_f = [int(r["passed"]) for r in rows if f in r["reading"].split("+")[1:]]
            without = [int(r["passed"]) for r in rows if f not in r["reading"].split("+")[1:]]
            eff[f] = (np.mean(with_f) - np.mean(without) if with_f and without else np.nan, len(with_f), len(without))
        out[d] = eff
    return out


def ranked_figure(seed_rows, ranked, path):
    """Claims passed per seed for every reading, best first: the median as a bar, the seeds as
    dots, coloured by the damping form."""
    colours = {"written": "tab:grey", "clamped": "tab:red", "closing": "tab:blue"}
    fig, ax = plt.subplots(figsize=(7, 0.28 * len(ranked) + 1.2))
    for y, name in enumerate(ranked):
        passed = [int(r["passed"]) for r in seed_rows if r["reading"] == name]
        if not passed:
            continue
        c = colours.get(name.split("+")[0], "k")
        ax.barh(y, np.median(passed), color=c, alpha=0.35, height=0.7)
        jitter = (np.arange(len(passed)) - (len(passed) - 1) / 2) * 0.06
        ax.plot(passed, y + jitter, "o", ms=2.5, color=c)
    ax.set_yticks(range(len(ranked)))
    ax.set_yticklabels(ranked, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 12)
    ax.set_xlabel("claims a seed passes (of 12): median (bar) and each seed (dots)")
    for name, c in colours.items():
        ax.plot([], [], "s", color=c, alpha=0.6, label=name)
    ax.legend(title="damping", fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def claims_figure(claim_rows, ranked, path):
    """The fraction of seeds that pass each claim, reading by reading (best first)."""
    ids = list(dict.fromkeys(r["claim"] for r in claim_rows))
    frac = {(r["reading"], r["claim"]): float(r["fraction"]) for r in claim_rows}
    M = np.array([[frac.get((name, k), np.nan) for k in ids] for name in ranked])
    fig, ax = plt.subplots(figsize=(7.5, 0.28 * len(ranked) + 1.6))
    im = ax.imshow(M, aspect="auto", cmap="Greens", vmin=0, vmax=1)
    for (y, x), v in np.ndenumerate(M):
        if np.isfinite(v) and v >= 0.75:
            ax.text(x, y, "R", ha="center", va="center", fontsize=6, color="white")
    ax.set_xticks(range(len(ids)))
    ax.set_xticklabels(ids, rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(ranked)))
    ax.set_yticklabels(ranked, fontsize=7)
    fig.colorbar(im, ax=ax, label="fraction of seeds passing (R: reproduced, >= 0.75)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--best", required=True)
    ap.add_argument("--runs-seconds", type=int, default=None)
    ap.add_argument("--total-seconds", type=int, default=None)
    ap.add_argument("--command", default="bash scripts/experiments/paper-readings.sh")
    ap.add_argument("--docs", default="docs")
    a = ap.parse_args(argv[1:])
    out, docs = a.out, a.docs
    figdir = os.path.join(docs, "figures", "readings")
    os.makedirs(figdir, exist_ok=True)
    claims = read_csv(os.path.join(out, "readings.csv"))
    seeds = read_csv(os.path.join(out, "readings_seeds.csv"))
    table = open(os.path.join(out, "readings.md")).read()
    ranked = [l.strip() for l in open(os.path.join(out, "readings_ranked.txt")) if l.strip()]

    spans = [records_span(out), records_span(os.path.join(out, "heating"))]
    ran = (f" The runs: {spans[0][0]} of the readings sweep in {spans[0][1] / 60:.0f} min from the first start to "
           f"the last end, and {spans[1][0]} numerical-heating runs in {spans[1][1] / 60:.0f} min, two at a time on "
           f"this 2-core machine ({(spans[0][2] + spans[1][2]) / 3600:.1f} h of run time in all; the sweeps' "
           "`records/`).")
    L = ["# Which reading of the paper reproduces it: results", "",
         f"Generated by `{a.command}` on {datetime.date.today().isoformat()}"
         + (f"; this call took {a.total_seconds} s, {a.runs_seconds} s of it in the sweeps (runs already complete"
            " are kept)" if a.total_seconds is not None else "")
         + "." + ran + " The method and what the numbers mean: "
         "[paper-reproduction.md](paper-reproduction.md#which-reading-reproduces-the-paper).",
         "", f"{len(ranked)} readings, {len(seeds)} seed rows (a seed is one run of each of the three cases).", "",
         "## Ranked table", "", table, "![claims per seed](../figures/readings/ranked.png)", "",
         "![claims by reading](../figures/readings/claims.png)", "",
         "## Each claim's best reading", "",
         "| claim | best fraction of seeds | reached by | readings that reproduce it (>= 75 % of seeds) |",
         "|---|---|---|---|"]
    ranked_figure(seeds, ranked, os.path.join(figdir, "ranked.png"))
    claims_figure(claims, ranked, os.path.join(figdir, "claims.png"))
    ids = list(dict.fromkeys(r["claim"] for r in claims))
    never = []
    for k in ids:
        rows = [r for r in claims if r["claim"] == k]
        best = max(float(r["fraction"]) for r in rows)
        who = [r["reading"] for r in rows if float(r["fraction"]) == best]
        rep = [r["reading"] for r in rows if r["verdict"] == "reproduced"]
        if not rep:
            never.append(k)
        shown = ", ".join(f"`{w}`" for w in who[:3]) + (f" and {len(who) - 3} more" if len(who) > 3 else "")
        L.append(f"| {k} | {best:.2f} | {shown} | {len(rep)} |")
    L += ["", "Claims no reading reproduces: " + (", ".join(never) if never else "none") + ".", "",
          "## Main effects of the fractional design", "",
          "Per damping form, the mean number of claims a seed passes (of 12) with the choice read the "
          "other way, minus the mean without it, over the design's 8 readings (4 with, 4 without, 8 seeds each). "
          "Resolution III: each main effect is confounded with two-factor interactions of the other choices.", "",
          "| damping | " + " | ".join(FACTORS) + " |", "|---|" + "---|" * len(FACTORS)]
    for d, eff in main_effects(seeds).items():
        L.append(f"| {d} | " + " | ".join("—" if not np.isfinite(e[0]) else f"{e[0]:+.2f}" for e in eff.values()) + " |")
    heat_md = os.path.join(out, "heating", "heating.md")
    if os.path.exists(heat_md):
        L += ["", "## Numerical heating", "", open(heat_md).read().strip(), "",
              "![numerical heating](../figures/readings/heating.png)"]
        shutil.copy(os.path.join(out, "heating", "heating.png"), os.path.join(figdir, "heating.png"))
    L += ["", f"## Figures 3-17: the literal reading (left) and the best, `{a.best}` (right)", "",
          "Each figure as `scripts/analysis/paper_figures.py` draws it (its docstring says what is drawn), "
          "from the readings sweep's 8 seeds.", "", "| literal (`written`) | best |", "|---|---|"]
    for side, reading in (("literal", "written"), ("best", a.best)):
        os.makedirs(os.path.join(figdir, side), exist_ok=True)
        for name in FIGURES:
            src = os.path.join(out, "views", reading, "figures", name + ".png")
            if os.path.exists(src):
                shutil.copy(src, os.path.join(figdir, side, name + ".png"))
    for name in FIGURES:
        cells = []
        for side in ("literal", "best"):
            p = os.path.join(figdir, side, name + ".png")
            cells.append(f"![{name} {side}](../figures/readings/{side}/{name}.png)" if os.path.exists(p) else "—")
        L.append("| " + " | ".join(cells) + " |")
    path = os.path.join(docs, "reports", "paper-readings-results.md")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")
    print("wrote", path, "and", figdir)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
