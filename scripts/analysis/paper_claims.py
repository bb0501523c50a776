#!/usr/bin/python3
"""Checks the paper's claims against a reproduce-paper.sh output directory.

Usage: /usr/bin/python3 scripts/analysis/paper_claims.py OUT
       /usr/bin/python3 scripts/analysis/paper_claims.py --readings OUT
  --readings: OUT/runs/<reading>/<case>/seed<k>.h5 (configs/sweeps/paper-readings.yaml): every
  reading scored seed by seed against the paper's 12 claims (READING_CLAIMS below, each with the
  test a seed passes); a reading reproduces a claim when >= 75 % of its seeds pass it, partly at
  >= 50 %. Writes OUT/readings.md (the ranked table and the claims), readings.csv and
  readings_seeds.csv.
  reads OUT/runs/<case>/seed<k>.h5 (and OUT/logs/*/seed<k>.wall, OUT/wall_time.txt) and writes
  OUT/claims.md and OUT/claims.csv: one row per claim with the paper's statement, our metric,
  our value over seeds (a fraction, or median [IQR] over seeds, never a single run), the
  threshold that decides the verdict, and the verdict (reproduced / partly / not reproduced).
  A row whose values are all missing (e.g. a --quick run that ends before 90 s) gets the verdict
  "no data". Runs that did not finish (status other than completed / steady_state) still count with the
  data they have; their number is reported per case.

Definitions ("frame" = trajectory frame, every 0.5 s; "window" = 5 s profile record; h = height
of a disc centre above the bed centre line y = 0; "block" = the largest cluster of a frame,
clusters from /observables/clusters, lambda = 2.2, 5 s link time):
 (a)-(d) are evaluated on smooth-20 and, as extra rows marked "variant", on smooth-20-clamp.
 (a) smooth-20 kink: fraction of seeds with /observables/regime kink_detected; median [IQR] of
     kink_time_s over the seeds with a kink. The detector also fires on the end of the decay
     after the landing, so the verdict uses "paper-like" kinks only: detected, with
     slope_before_J_per_s > 0 and slope_after_J_per_s > slope_before (the energy rises and
     its rise steepens, as in fig. 3). Reproduced: fraction >= 0.75 and median in
     [90, 110] s; partly: fraction >= 0.5, or fraction >= 0.25 with median in [90, 110] s.
 (b) one block below h ~ 100 m: in the frame nearest t (t = 90 s; and kink - 5 s for each seed
     with a kink), share = (discs with h < 100 m in the largest cluster) / (discs with h < 100 m);
     p90 = 90th percentile of the block members' h. Reproduced: median share >= 0.7 and median
     p90 in [60, 140] m; partly: median share >= 0.4.
 (c) surface 1.3-1.5x faster than the block: in each frame of the 5 s around t (11 frames),
     ratio = mean |v_x| of non-cluster discs above the block's highest member / mean |v_x| of the
     block members; per seed the mean over frames that have such surface discs. A seed with no
     free disc above the block in any frame has no ratio and counts against the claim.
     Reproduced: median in [1.2, 1.6] and at most 1/4 of the seeds without free discs; partly:
     median in [1.05, 2.0].
 (d) density profile unchanged across the kink: max over bins of |area_fraction(90 s window) -
     area_fraction(110 s window)|, bins with area fraction > 0.1 in both; and the same between
     the window ending before each seed's own kink and the one starting after it. Reproduced:
     median <= 0.15; partly: median <= 0.3.
 (e) rough-20 energy roughly parabolic, no kink: R^2 of a least-squares parabola in t fitted to
     T(t), t in [10, 100] s (for contrast, the same R^2 on smooth-20); fraction of seeds with
     no kink detected. Reproduced: median R^2 >= 0.98 and no-kink fraction >= 0.75; partly: one
     of the two.
 (f) rough-20 three zones at t = 80 s (window containing 80 s): u(h) = -v_x profile; the dense
     flow spans the bins from the lowest to the highest with area fraction > 0.1; slopes du/dh
     of linear fits in its lower third (s_low) and middle third (s_mid); u_top = mean u of the
     bins above the dense top with area fraction > 0.005. Three zones if s_low > 0, s_mid <
     0.5 s_low, and u_top > 1.1 mean u of the middle third. Cluster density has an interior
     maximum if its maximum over the dense bins is not in the lowest or highest dense bin and
     exceeds both of those by >= 0.1. Reproduced: both fractions >= 0.75; partly: either >= 0.5.
 (g) rotational energy negligible: per seed the median over t >= 1 s of T_rot / T_trans; per
     case the median [IQR] over seeds. Reproduced: median < 0.05; partly: < 0.15.
 (h) steady state at 10 degrees: fraction of seeds with steady_reached (the simulator's
     criterion: mean T of the last window within the scene's tolerance of the window before);
     median steady_time_s; mean T per disc over the last 20 s; the relative change between the
     mean T of the last two 20 s intervals; "rising" = the last-20 s mean T exceeds twice the
     mean T over [20, 40] s (the energy saturates from below as in fig. 17, rather than the
     flow coming to rest). Reproduced: steady fraction >= 0.75, median change < 0.05 and rising
     fraction >= 0.75; partly: steady fraction >= 0.5 or median change < 0.05.
 (i) N = 250 / 1000 and other variants give the same picture as the base (smooth-20, N = 400):
     kink fraction, and the median over seeds of T per disc at 50, 100, 150 s divided by the
     base case's. Same picture (reproduced) if |kink fraction difference| <= 0.25 and all three
     ratios within [0.67, 1.5]; partly if one of the two holds. The paper claims this for
     N >= 250 and for a doubled dt; for R = 20 m, the clamped normal force, the infinite-mass
     bed and the Gear integrator the row is a robustness check of our own.
Run times: median [IQR] wall time per run and the sum per case, from the .wall files.
"""
import csv
import os
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import chute_data as cd  # noqa: E402

warnings.simplefilter("ignore", RuntimeWarning)


def miqr(vals, fmt="{:.3g}"):
    v = np.asarray([x for x in vals if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return "n/a (0 seeds)", np.nan
    q1, m, q3 = np.percentile(v, [25, 50, 75])
    return f"{fmt.format(m)} [{fmt.format(q1)}, {fmt.format(q3)}] (n={len(v)})", float(m)


def frac(flags):
    flags = list(flags)
    if not flags:
        return "n/a (0 seeds)", np.nan
    k = sum(bool(x) for x in flags)
    return f"{k}/{len(flags)} = {k/len(flags):.2f}", k / len(flags)


def verdict(rep, part):
    return "reproduced" if rep else ("partly" if part else "not reproduced")


def block_metrics(run, t):
    """(share below 100 m, p90 height of block, mean surface/block speed ratio) around t."""
    if run.clusters is None or len(run.traj_time) == 0 or not np.isfinite(t):
        return np.nan, np.nan, np.nan, 0
    i0 = run.frame_index(t)
    if abs(run.traj_time[i0] - t) > 1.0:
        return np.nan, np.nan, np.nan, 0
    share = p90 = np.nan
    ratios = []
    nframes = 0
    for i in np.nonzero(np.abs(run.traj_time - t) <= 2.5 + 1e-9)[0]:
        _, pos, vel, cid = run.frame(i)
        if cid is None:
            continue
        nframes += 1
        h = pos[:, 1]
        ids, counts = np.unique(cid[cid >= 0], return_counts=True)
        if len(ids) == 0:
            if i == i0:
                share = 0.0
            continue
        big = ids[np.argmax(counts)]
        blk = cid == big
        if i == i0:
            low = h < 100.0
            share = (blk & low).sum() / max(low.sum(), 1)
            p90 = float(np.percentile(h[blk], 90))
        surf = (cid < 0) & (h > h[blk].max())
        if surf.sum() and vel is not None:
            vb = np.abs(vel[blk, 0]).mean()
            if vb > 0:
                ratios.append(np.abs(vel[surf, 0]).mean() / vb)
    return share, p90, (float(np.mean(ratios)) if ratios else np.nan), nframes


def paper_like_kink(run):
    """A kink of the paper's kind: rising on both sides, slope steeper after (chute_data.Run)."""
    return run.kink_detected


def max_daf(run, j1, j2):
    if run.profiles is None or j1 is None or j2 is None:
        return np.nan
    a, b = run.profiles["area_fraction"][j1], run.profiles["area_fraction"][j2]
    m = (a > 0.1) & (b > 0.1)
    return float(np.nanmax(np.abs(a[m] - b[m]))) if m.any() else np.nan


def parabola_r2(run, t0=10.0, t1=100.0):
    t, v = run.E("kinetic_translational")
    m = (t >= t0) & (t <= t1)
    if m.sum() < 10:
        return np.nan
    c = np.polyfit(t[m], v[m], 2)
    res = v[m] - np.polyval(c, t[m])
    ss = ((v[m] - v[m].mean()) ** 2).sum()
    return float(1 - (res ** 2).sum() / ss) if ss > 0 else np.nan


def slope(h, u):
    m = np.isfinite(u)
    return float(np.polyfit(h[m], u[m], 1)[0]) if m.sum() >= 2 else np.nan


def zones(run, t=80.0):
    j = run.profile_record(t, "contains") if run.profiles is not None else None
    if j is None:
        return np.nan, np.nan, False, False
    h = run.bin_centres()
    af = run.profiles["area_fraction"][j]
    u = -run.profiles["velocity_x"][j]
    cdn = run.profiles["cluster_density"][j]
    dense = np.nonzero(af > 0.1)[0]
    if len(dense) < 6:
        return np.nan, np.nan, False, False
    lo, hi = dense[0], dense[-1]
    idx = np.arange(lo, hi + 1)
    n3 = len(idx) // 3
    low, mid = idx[:n3], idx[n3:2 * n3]
    s_low, s_mid = slope(h[low], u[low]), slope(h[mid], u[mid])
    top = np.arange(hi + 1, len(h))
    top = top[af[top] > 0.005]
    u_top = np.nanmean(u[top]) if len(top) else np.nan
    three = bool(s_low > 0 and s_mid < 0.5 * s_low and np.isfinite(u_top)
                 and u_top > 1.1 * np.nanmean(u[mid]))
    c = cdn[idx]
    if np.all(~np.isfinite(c)):
        interior = False
    else:
        k = int(np.nanargmax(c))
        interior = bool(0 < k < len(c) - 1 and c[k] - np.nan_to_num(c[0]) >= 0.1
                        and c[k] - np.nan_to_num(c[-1]) >= 0.1)
    return s_low, s_mid, three, interior


def rot_ratio(run):
    t, tr = run.E("kinetic_translational")
    _, rr = run.E("kinetic_rotational")
    m = (t >= 1.0) & (tr > 0)
    return float(np.median(rr[m] / tr[m])) if m.any() else np.nan


def T_per_disc(runs, t):
    return float(np.nanmedian([r.energy_at("kinetic_translational", t) / r.N for r in runs])) \
        if runs else np.nan


# ---------------------------------------------------------------------------------------------
# Readings: every reading of the open choices scored against the paper's 12 claims, seed by seed
# (--readings OUT; OUT/runs/<reading>/<case>/seed<k>.h5 from configs/sweeps/paper-readings.yaml).

READING_CLAIMS = (
    ("kink", "smooth 20°: the energy rises with a sharp kink (fig. 3)",
     "a paper-like kink (rising on both sides, the slope at least 3 times steeper after it)"),
    ("kink_time", "... between 90,000 and 110,000 steps",
     "that kink at 90 s <= t <= 110 s"),
    ("block", "low-energy regime: all grains below h ~ 100 form one block (fig. 4)",
     "at t_low: the largest cluster holds >= 0.7 of the discs with h < 100 m, its members' 90th height percentile in [60, 140] m"),
    ("surface", "... the free surface grains are 1.3-1.5 times as fast as the block (fig. 6)",
     "at t_low (11 frames, ±2.5 s): mean |v_x| of the free discs above the block / the block's in [1.2, 1.6]"),
    ("density", "the density profile barely changes across the kink (figs 5, 9)",
     "max |Δ area fraction| <= 0.15 between the windows before and after the seed's kink (without a kink: the 90 s and 110 s windows), bins > 0.1 in both"),
    ("breakup", "high-energy regime: the block breaks into many smaller clusters (fig. 8)",
     "at t_high: >= 3 clusters of >= 3 discs, the largest at most half the size of the block at t_low"),
    ("shear", "... the velocity rises continually from the bed to the top (fig. 10)",
     "in the window at t_high: Spearman rank correlation of -v_x with h over the dense bins (area fraction > 0.1) >= 0.9, and no step between neighbouring bins above 0.3 of the total rise"),
    ("parabolic", "rough 20°: the energy is roughly parabolic in time, with no kink (fig. 12)",
     "R² >= 0.98 of a parabola fitted to T(t) over 10-100 s, and no paper-like kink"),
    ("zones", "rough 20°: three zones in the velocity profile (fig. 15)",
     "in the 80 s window: u = -v_x rises in the lower third of the dense flow (s_low > 0), is flat in the middle third (s_mid < 0.5 s_low), and the grains above the dense top are faster (u_top > 1.1 u_mid)"),
    ("cluster_middle", "rough 20°: the cluster density is highest in the middle zone (fig. 16)",
     "at 80 s: the cluster density's maximum over the dense bins is interior and exceeds both ends by >= 0.1"),
    ("rotation", "the rotational energy is negligible (all cases)",
     "median over t >= 1 s of T_rot / T_trans < 0.05 in each of the seed's three runs"),
    ("steady", "10°: the energy rises and saturates to a steady state (fig. 17)",
     "steady_reached, the last two 20 s means of T within 5 %, and the plateau above twice the mean T over 20-40 s"),
)
REPRODUCED_FRACTION = 0.75  # of the seeds: reproduced; PARTLY_FRACTION: partly
PARTLY_FRACTION = 0.5


def regime_times(run):
    """(t_low, t_high): the low-energy snapshot (90 s, or 5 s before an earlier kink) and the
    high-energy one (110 s, or 10 s after an earlier kink), as the paper's figs 4 and 8."""
    k = run.kink_time
    if np.isfinite(k):
        return min(90.0, k - 5.0), min(110.0, k + 10.0)
    return 90.0, 110.0


def cluster_sizes(run, t):
    """Sizes of the clusters in the trajectory frame nearest t (within 1 s), largest first."""
    if run.clusters is None or len(run.traj_time) == 0 or not np.isfinite(t):
        return None
    i = run.frame_index(t)
    if abs(run.traj_time[i] - t) > 1.0:
        return None
    _, _, _, cid = run.frame(i)
    if cid is None:
        return None
    _, counts = np.unique(cid[cid >= 0], return_counts=True)
    return np.sort(counts)[::-1]


def rank_correlation(a, b):
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    if ra.std() == 0 or rb.std() == 0:
        return np.nan
    return float(np.corrcoef(ra, rb)[0, 1])


def continual_rise(run, t):
    """(Spearman of u with h, largest neighbour step / total rise) over the dense bins of the
    profile window containing t."""
    j = run.profile_record(t, "contains") if run.profiles is not None else None
    if j is None or run.end_time < t - 2.5:
        return np.nan, np.nan
    af = run.profiles["area_fraction"][j]
    u = -run.profiles["velocity_x"][j]
    h = run.bin_centres()
    dense = np.nonzero((af > 0.1) & np.isfinite(u))[0]
    if len(dense) < 6:
        return np.nan, np.nan
    rise = u[dense].max() - u[dense].min()
    step = np.abs(np.diff(u[dense])).max() / rise if rise > 0 else np.nan
    return rank_correlation(h[dense], u[dense]), float(step)


def seed_claims(S, R, T):
    """{claim id: bool} for one seed's three runs (None where a run is missing: the claim fails)."""
    c = {k: False for k, _, _ in READING_CLAIMS}
    if S is not None:
        c["kink"] = bool(S.kink_detected)
        c["kink_time"] = bool(S.kink_detected and 90.0 <= S.kink_time <= 110.0)
        t_low, t_high = regime_times(S)
        share, p90, ratio, _ = block_metrics(S, t_low)
        c["block"] = bool(np.isfinite(share) and share >= 0.7 and 60.0 <= p90 <= 140.0)
        c["surface"] = bool(np.isfinite(ratio) and 1.2 <= ratio <= 1.6)
        if S.kink_detected:
            daf = max_daf(S, S.profile_record(S.kink_time, "before"), S.profile_record(S.kink_time, "after"))
        else:
            daf = max_daf(S, S.profile_record(90, "contains"), S.profile_record(110, "contains")) \
                if S.end_time >= 110 else np.nan
        c["density"] = bool(np.isfinite(daf) and daf <= 0.15)
        low, high = cluster_sizes(S, t_low), cluster_sizes(S, t_high)
        if low is not None and high is not None and len(low):
            c["breakup"] = bool((high >= 3).sum() >= 3 and (high[0] if len(high) else 0) <= 0.5 * low[0])
        rho, step = continual_rise(S, t_high)
        c["shear"] = bool(np.isfinite(rho) and rho >= 0.9 and step <= 0.3)
    if R is not None:
        r2 = parabola_r2(R)
        c["parabolic"] = bool(np.isfinite(r2) and r2 >= 0.98 and not R.kink_detected)
        _, _, three, interior = zones(R)
        c["zones"], c["cluster_middle"] = bool(three), bool(interior)
    rot = [rot_ratio(x) if x is not None else np.nan for x in (S, R, T)]
    c["rotation"] = bool(all(np.isfinite(x) and x < 0.05 for x in rot))
    if T is not None:
        t, v = T.E("kinetic_translational")
        if len(t) and t[-1] >= 60:
            te = t[-1]
            a = v[t > te - 20].mean()
            b = v[(t > te - 40) & (t <= te - 20)].mean()
            early = v[(t >= 20) & (t <= 40)].mean()
            change = abs(a - b) / b if b > 0 else np.inf
            c["steady"] = bool(T.regime.get("steady_reached", False) and change < 0.05 and a > 2 * early)
    return c


def score_readings(out):
    """Scores every reading under OUT/runs; writes OUT/readings.md, readings.csv (a row per
    reading and claim) and readings_seeds.csv (a row per reading and seed). Returns the rows of
    the ranked table."""
    readings = sorted(d for d in os.listdir(os.path.join(out, "runs"))
                      if os.path.isdir(os.path.join(out, "runs", d)))
    ids = [k for k, _, _ in READING_CLAIMS]
    table, claim_rows, seed_rows = [], [], []
    for name in readings:
        cases = cd.load_cases(out, runs=os.path.join("runs", name))
        by_seed = {}
        for case, runs in cases.items():
            for r in runs:
                by_seed.setdefault(r.seed, {})[case] = r
        seeds = sorted(s for s in by_seed if s is not None)
        if not seeds:
            continue
        per_seed = {}
        failed = 0
        for s in seeds:
            got = by_seed[s]
            failed += sum(not r.ok for r in got.values())
            per_seed[s] = seed_claims(got.get("smooth-20"), got.get("rough-20"), got.get("steady-10"))
            ratios = [rot_ratio(r) for r in got.values()]
            seed_rows.append(dict(reading=name, seed=s, passed=sum(per_seed[s].values()),
                                  rotation_ratio=f"{np.nanmax(ratios):.3g}" if np.isfinite(ratios).any() else "nan",
                                  **{k: int(per_seed[s][k]) for k in ids}))
        frac_of = {k: np.mean([per_seed[s][k] for s in seeds]) for k in ids}
        reproduced = [k for k in ids if frac_of[k] >= REPRODUCED_FRACTION]
        partly = [k for k in ids if PARTLY_FRACTION <= frac_of[k] < REPRODUCED_FRACTION]
        counts = np.array([sum(per_seed[s].values()) for s in seeds])
        rot = [float(r["rotation_ratio"]) for r in seed_rows if r["reading"] == name]
        kinks = [by_seed[s]["smooth-20"].kink_time for s in seeds if "smooth-20" in by_seed[s]
                 and by_seed[s]["smooth-20"].kink_detected]
        for k in ids:
            claim_rows.append(dict(reading=name, claim=k, seeds=len(seeds), fraction=f"{frac_of[k]:.3f}",
                                   verdict="reproduced" if k in reproduced else "partly" if k in partly else "not reproduced"))
        table.append(dict(reading=name, k=len(reproduced), partly=len(partly), seeds=len(seeds),
                          seed_median=float(np.median(counts)), seed_min=int(counts.min()), seed_max=int(counts.max()),
                          reproduced=reproduced, partly_ids=partly, failed=failed,
                          runs=sum(len(v) for v in by_seed.values()),
                          rotation=float(np.nanmedian(rot)) if np.isfinite(rot).any() else np.nan,
                          kink=f"{len(kinks)}/{len(seeds)}" + (f" at {np.median(kinks):.0f} s" if kinks else "")))
    table.sort(key=lambda r: (-r["k"], -r["partly"], -r["seed_median"], r["reading"]))
    with open(os.path.join(out, "readings.csv"), "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=["reading", "claim", "seeds", "fraction", "verdict"])
        wr.writeheader()
        wr.writerows(claim_rows)
    with open(os.path.join(out, "readings_seeds.csv"), "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=["reading", "seed", "passed", "rotation_ratio"] + ids)
        wr.writeheader()
        wr.writerows(seed_rows)
    with open(os.path.join(out, "readings.md"), "w") as f:
        f.write(readings_markdown(table, out))
    with open(os.path.join(out, "readings_ranked.txt"), "w") as f:
        f.write("".join(r["reading"] + "\n" for r in table))
    print("wrote", os.path.join(out, "readings.md"), "readings.csv, readings_seeds.csv and readings_ranked.txt")
    return table


def readings_markdown(table, out):
    lines = ["| rank | reading | claims reproduced (of 12) | partly | claims per seed, median [min, max] | "
             "smooth-20 kinks | T_rot / T_trans | reproduced | runs that did not complete |",
             "|---|---|---|---|---|---|---|---|---|"]
    for i, r in enumerate(table, 1):
        lines.append(f"| {i} | `{r['reading']}` | {r['k']} | {r['partly']} | {r['seed_median']:g} "
                     f"[{r['seed_min']}, {r['seed_max']}] (n={r['seeds']}) | {r['kink']} | {r['rotation']:.3g} | "
                     f"{', '.join(r['reproduced']) or '—'} | {r['failed']} of {r['runs']} |")
    legend = ["", "T_rot / T_trans: per seed the largest over its three runs of the run's median over t >= 1 s "
              "(claim `rotation`), median over the seeds.", "",
              "Claims (a reading reproduces a claim when at least "
              f"{REPRODUCED_FRACTION:.0%} of its seeds pass it, partly at {PARTLY_FRACTION:.0%}; "
              "t_low = 90 s, or 5 s before a kink that comes earlier; t_high = 110 s, or 10 s after such a kink):", "",
              "| claim | the paper | passed by a seed when |", "|---|---|---|"]
    esc = lambda text: text.replace("|", "\\|")
    legend += [f"| {k} | {esc(p)} | {esc(t)} |" for k, p, t in READING_CLAIMS]
    return "\n".join(lines + legend) + "\n"


def main(argv):
    if len(argv) == 3 and argv[1] == "--readings":
        score_readings(argv[2])
        return 0
    if len(argv) != 2:
        print(__doc__)
        return 1
    out = argv[1]
    cases = cd.load_cases(out)
    rows = []

    def add(cid, claim, metric, value, threshold, v, has_data=True):
        if not has_data:
            v = "no data"
        rows.append(dict(id=cid, claim=claim, metric=metric, value=value, threshold=threshold,
                         verdict=v))

    S = cases.get("smooth-20", [])
    Rb = cases.get("rough-20", [])
    T = cases.get("steady-10", [])

    # (a)-(d) on the base case, and the same metrics on the clamped-force variant (ours)
    for cname, S_ in (("smooth-20", S), ("smooth-20-clamp", cases.get("smooth-20-clamp", []))):
        if not S_:
            continue
        tag = "" if cname == "smooth-20" else f" [variant {cname}, not the paper's case]"
        # (a)
        if S_:
            fs, f = frac(r.kink_detected for r in S_)
            ts, _ = miqr([r.kink_time for r in S_ if r.kink_detected], "{:.1f}")
            like = [r for r in S_ if paper_like_kink(r)]
            fl_s, fl = frac(paper_like_kink(r) for r in S_)
            tl_s, tm = miqr([r.kink_time for r in like], "{:.1f}")
            inwin = np.isfinite(tm) and 90 <= tm <= 110
            add("a", f"Smooth bed, 20°: the kinetic energy rises with a sharp kink (between 90,000 and 110,000 steps){tag}",
                "fraction of seeds with a detected kink (simulator's detector); of those, 'paper-like' = energy rising before and after and the slope increasing at the break; median [IQR] kink times (s)",
                f"detected {fs}, kink time {ts}; paper-like {fl_s}, kink time {tl_s}",
                "on paper-like kinks — reproduced: fraction >= 0.75 and median in [90,110] s; partly: fraction >= 0.5, or >= 0.25 with median in [90,110] s",
                verdict(fl >= 0.75 and inwin, fl >= 0.5 or (fl >= 0.25 and inwin)))
        # (b), (c)
        if S_:
            for label, tsel in (("t = 90 s", lambda r: 90.0),
                                ("kink - 5 s", lambda r: r.kink_time - 5 if r.kink_detected else np.nan)):
                res = [block_metrics(r, tsel(r)) for r in S_]
                if not any(np.isfinite(x[0]) for x in res):
                    add("b", f"One block below h ~ 100 in the low-energy regime ({label}){tag}", "share / p90", "n/a (no frames near that time)", "-", "no data")
                    continue
                ss, sm = miqr([x[0] for x in res], "{:.2f}")
                ps, pm = miqr([x[1] for x in res], "{:.0f}")
                add("b", f"Low-energy regime ({label}): all grains at the bottom (h < 100) form one large block{tag}",
                    "largest cluster's share of the discs with h < 100 m; 90th percentile of its members' h (m)",
                    f"share {ss}; p90 {ps} m",
                    "reproduced: median share >= 0.7 and median p90 in [60,140] m; partly: median share >= 0.4",
                    verdict(sm >= 0.7 and 60 <= pm <= 140, sm >= 0.4), np.isfinite(sm))
                rs, rm = miqr([x[2] for x in res], "{:.2f}")
                nofree = sum(1 for x in res if x[3] > 0 and not np.isfinite(x[2]))
                add("c", f"Low-energy regime ({label}): free surface grains are 1.3 to 1.5 times as fast as the block{tag}",
                    "mean |v_x| of non-cluster discs above the block's top / mean |v_x| of block members (11 frames, ±2.5 s); seeds with no free disc above the block in any of those frames count against the claim",
                    f"{rs}; {nofree}/{sum(1 for x in res if x[3] > 0)} seeds without free discs above the block",
                    "reproduced: median in [1.2,1.6] and at most 1/4 of the seeds without free discs; partly: median in [1.05,2.0]",
                    verdict(np.isfinite(rm) and 1.2 <= rm <= 1.6 and nofree <= 0.25 * len(res),
                            np.isfinite(rm) and 1.05 <= rm <= 2.0),
                    np.isfinite(rm) or nofree > 0)
        # (d)
        if S_:
            d1 = [max_daf(r, r.profile_record(90, "contains"), r.profile_record(110, "contains")) for r in S_
                  if r.profiles is not None and r.end_time >= 110]
            ds, dm = miqr(d1, "{:.3f}")
            add("d", f"The density profile differs not significantly between the regimes (fig. 5 vs 9){tag}",
                "max |Δ area fraction| between the 90 s and 110 s windows, bins with area fraction > 0.1 in both",
                ds, "reproduced: median <= 0.15; partly: median <= 0.3",
                verdict(np.isfinite(dm) and dm <= 0.15, np.isfinite(dm) and dm <= 0.3), np.isfinite(dm))
            d2 = [max_daf(r, r.profile_record(r.kink_time, "before"), r.profile_record(r.kink_time, "after"))
                  for r in S_ if r.kink_detected]
            ds, dm = miqr(d2, "{:.3f}")
            add("d", f"... and across each seed's own kink{tag}",
                "max |Δ area fraction| between the window ending before and the window starting after the kink",
                ds, "reproduced: median <= 0.15; partly: median <= 0.3",
                verdict(np.isfinite(dm) and dm <= 0.15, np.isfinite(dm) and dm <= 0.3), np.isfinite(dm))
    # (e)
    if Rb:
        rs, rm = miqr([parabola_r2(r) for r in Rb], "{:.4f}")
        ns, nf = frac(not paper_like_kink(r) for r in Rb)
        sm_s, _ = miqr([parabola_r2(r) for r in S], "{:.4f}") if S else ("n/a", np.nan)
        a_ok = np.isfinite(rm) and rm >= 0.98
        add("e", "Rough bed, 20°: the energy has roughly a parabolic shape, no kink",
            "R² of a parabola fit to T(t), t in [10,100] s; fraction of seeds without a paper-like kink",
            f"R² {rs} (smooth-20 for contrast: {sm_s}); no kink {ns}",
            "reproduced: median R² >= 0.98 and no-kink fraction >= 0.75; partly: one of the two",
            verdict(a_ok and nf >= 0.75, a_ok or nf >= 0.75))
    # (f)
    if Rb:
        z = [zones(r) for r in Rb]
        ls, _ = miqr([x[0] for x in z], "{:.3g}")
        ms, _ = miqr([x[1] for x in z], "{:.3g}")
        ts_, tf = frac(x[2] for x in z)
        is_, if_ = frac(x[3] for x in z)
        add("f", "Rough bed: three zones — velocity rising with h near the bed, a block-gliding plateau, fast grains on top; cluster density highest in the middle zone",
            "from the 80 s window: du/dh in the lower third (s_low, 1/s) and middle third (s_mid) of the dense flow; three zones if s_low > 0, s_mid < 0.5 s_low, u_top > 1.1 u_mid; cluster density interior maximum",
            f"s_low {ls}; s_mid {ms}; three zones {ts_}; interior cluster-density maximum {is_}",
            "reproduced: both fractions >= 0.75; partly: either >= 0.5",
            verdict(tf >= 0.75 and if_ >= 0.75, tf >= 0.5 or if_ >= 0.5))
    # (g)
    for name, runs in (("smooth-20", S), ("rough-20", Rb), ("steady-10", T)):
        if not runs:
            continue
        gs, gm = miqr([rot_ratio(r) for r in runs], "{:.3g}")
        add("g", f"Rotational energy is negligible ({name})",
            "median over t >= 1 s of T_rot / T_trans", gs,
            "reproduced: median < 0.05; partly: < 0.15",
            verdict(np.isfinite(gm) and gm < 0.05, np.isfinite(gm) and gm < 0.15))
    # (h)
    if T:
        fs, f = frac(r.regime.get("steady_reached", False) for r in T)
        st, _ = miqr([float(r.regime.get("steady_time_s", np.nan)) for r in T
                      if r.regime.get("steady_reached", False)], "{:.0f}")
        ends, chg, rising = [], [], []
        for r in T:
            t, v = r.E("kinetic_translational")
            if len(t) == 0:
                continue
            te = t[-1]
            a = v[(t > te - 20)].mean()
            b = v[(t > te - 40) & (t <= te - 20)].mean()
            early = v[(t >= 20) & (t <= 40)].mean() if (t >= 40).any() else np.nan
            ends.append(a / r.N)
            chg.append(abs(a - b) / b if b > 0 else np.nan)
            rising.append(bool(np.isfinite(early) and a > 2 * early))
        es, _ = miqr(ends, "{:.3g}")
        cs, cm = miqr(chg, "{:.3f}")
        rs_, rf = frac(rising)
        add("h", "At 10° the kinetic energy rises and saturates to a steady state (fig. 17; the paper: a steady state of high velocities)",
            "fraction of seeds with steady_reached (simulator: mean T of the last window within tolerance of the window before); median steady time (s); mean T per disc over the last 20 s (J); relative change of mean T between the last two 20 s intervals; fraction of seeds whose final plateau is above twice the mean T over [20, 40] s (saturation from below, not arrest)",
            f"steady {fs}; steady time {st} s; T_end per disc {es} J; change {cs}; rising to the plateau {rs_}",
            "reproduced: steady fraction >= 0.75, median change < 0.05 and rising fraction >= 0.75; partly: steady fraction >= 0.5 or median change < 0.05",
            verdict(f >= 0.75 and cm < 0.05 and rf >= 0.75, f >= 0.5 or (np.isfinite(cm) and cm < 0.05)))
    # (i)
    if S:
        bf = np.mean([paper_like_kink(r) for r in S])
        times = (50.0, 100.0, 150.0)
        base_T = [T_per_disc(S, t) for t in times]
        for c, claim in (("smooth-20-N250", "N = 250 gives the same qualitative results as N = 400 (paper: N >= 250)"),
                         ("smooth-20-N1000", "N = 1000 shows the same effects, only smoother profiles"),
                         ("smooth-20-dt2.5e-4", "A different time step gives the same results (paper: doubling dt; here dt/4)"),
                         ("smooth-20-R20", "Robustness (ours): R = 20 m instead of 10 m"),
                         ("smooth-20-clamp", "Robustness (ours): normal force clamped at >= 0"),
                         ("smooth-20-infmass", "Robustness (ours): bed contacts with M_eff = M (infinite-mass bed)"),
                         ("smooth-20-gear", "Robustness (ours): the paper's integrator gear-3/16 at dt = 5e-5 s")):
            runs = cases.get(c)
            if not runs:
                continue
            vf = np.mean([paper_like_kink(r) for r in runs])
            ratios = [T_per_disc(runs, t) / b if b > 0 else np.nan for t, b in zip(times, base_T)]
            rtxt = ", ".join(f"{t:g} s: {x:.2f}" for t, x in zip(times, ratios))
            fin = [x for x in ratios if np.isfinite(x)]
            r_ok = bool(fin) and all(0.67 <= x <= 1.5 for x in fin)
            k_ok = abs(vf - bf) <= 0.25
            bad = sum(not r.ok for r in runs)
            kt, _ = miqr([r.kink_time for r in runs if paper_like_kink(r)], "{:.1f}")
            add("i", claim,
                "paper-like kink fraction (variant vs base); median T per disc, variant / base, at 50/100/150 s",
                f"kinks {sum(paper_like_kink(r) for r in runs)}/{len(runs)} vs {sum(paper_like_kink(r) for r in S)}/{len(S)} (kink time {kt}); T ratio {rtxt}"
                + (f"; {bad} runs did not complete" if bad else ""),
                "reproduced: |kink fraction difference| <= 0.25 and all ratios in [0.67,1.5] (ratios at times a run reached); partly: one of the two",
                verdict(k_ok and r_ok, k_ok or r_ok), bool(fin))

    # run times and statuses; the matrix (OUT/matrix.tsv) tells which runs are missing
    planned = {}
    try:
        for line in open(os.path.join(out, "matrix.tsv")):
            parts = line.rstrip("\n").split("\t")
            if len(parts) >= 2:
                planned[parts[0]] = [int(x) for x in parts[1].split()]
    except OSError:
        pass
    rt_rows = []
    for c in planned:
        if c not in cases:
            rt_rows.append((c, f"0 of {len(planned[c])}", "not run", "", "", "0"))
    for c, runs in cases.items():
        w = [cd.read_wall(out, c, r.seed) for r in runs]
        ws, _ = miqr(w, "{:.0f}")
        st = {}
        for r in runs:
            st[r.status] = st.get(r.status, 0) + 1
        nplan = f" of {len(planned[c])}" if c in planned else ""
        rt_rows.append((c, f"{len(runs)}{nplan}", ", ".join(f"{k} {v}" for k, v in sorted(st.items())),
                        f"{runs[0].end_time:.0f}" if runs else "", ws, f"{np.nansum(w):.0f}"))

    order = {c: i for i, c in enumerate(planned)}
    rt_rows.sort(key=lambda r: order.get(r[0], len(order)))
    with open(os.path.join(out, "claims.csv"), "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=["id", "claim", "metric", "value", "threshold", "verdict"])
        wr.writeheader()
        wr.writerows(rows)
    wall = ""
    try:
        wall = open(os.path.join(out, "wall_time.txt")).read().strip()
    except OSError:
        pass
    esc = lambda s: str(s).replace("|", "\\|")
    with open(os.path.join(out, "claims.md"), "w") as f:
        f.write("# Paper claims vs chute-sim (Poeschel 1993)\n\n")
        f.write(f"Output directory: `{os.path.abspath(out)}`. Values are over seeds: a fraction, or "
                "median [interquartile range] (n = seeds with a value). Metric definitions and "
                "thresholds: `scripts/analysis/paper_claims.py` docstring.\n\n")
        f.write("| id | paper's claim | our metric | our value | verdict threshold | verdict |\n")
        f.write("|---|---|---|---|---|---|\n")
        for r in rows:
            f.write("| " + " | ".join(esc(r[k]) for k in ("id", "claim", "metric", "value", "threshold", "verdict")) + " |\n")
        f.write("\n## Runs per case\n\n| case | runs | status | end time (s, first seed) | wall time per run (s) | wall time sum (s) |\n|---|---|---|---|---|---|\n")
        for rr in rt_rows:
            f.write("| " + " | ".join(map(esc, rr)) + " |\n")
        if wall:
            f.write("\n## Wall time\n\n```\n" + wall + "\n```\n")
    print("wrote", os.path.join(out, "claims.md"), "and claims.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
