"""The readings table's arithmetic on inputs whose answers are known: the snapshot times follow
an early kink, a profile rising in steps or smoothly is told apart, a choice that adds two
claims per seed has a main effect of +2, and the design's first row in every damping block is
the text's reading (no token).

usage: /usr/bin/python3 tests/unit/test_readings_analysis.py
"""
import os
import sys

import numpy as np

root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(root, "scripts", "analysis"))
import paper_claims as pc  # noqa: E402
import readings_report as rr  # noqa: E402

failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what)
    if not condition:
        failures.append(what)


class FakeRun:
    """The parts of chute_data.Run that regime_times and continual_rise read."""

    def __init__(self, kink=np.nan, u=None):
        self.kink_time = kink
        self.end_time = 150.0
        h = np.arange(20) + 0.5
        self.profiles = None
        if u is not None:
            self.profiles = dict(window_start=np.array([107.5]), window_end=np.array([112.5]), time=np.array([110.0]),
                                 area_fraction=np.full((1, 20), 0.5), velocity_x=-np.asarray(u)[None, :],
                                 bin_edges=np.arange(21.0))
        self._h = h

    def profile_record(self, t, kind="contains"):
        return 0

    def bin_centres(self):
        return self._h


check(pc.regime_times(FakeRun()) == (90.0, 110.0), "no kink: the paper's snapshots, 90 s and 110 s")
check(pc.regime_times(FakeRun(kink=70.0)) == (65.0, 80.0), "a kink at 70 s: 5 s before, 10 s after")
check(pc.regime_times(FakeRun(kink=104.0)) == (90.0, 110.0), "a kink at 104 s: the paper's snapshots")

h = np.arange(20) + 0.5
rho, step = pc.continual_rise(FakeRun(u=0.3 * h), 110.0)
check(rho > 0.999 and step < 0.06, f"a linear rise: rank correlation 1, small steps ({rho:.3f}, {step:.3f})")
plug = np.where(h < 10, 1.0, 3.0) + 1e-3 * h
rho, step = pc.continual_rise(FakeRun(u=plug), 110.0)
check(step > 0.9, f"a block and a faster top: one step is the whole rise ({step:.3f})")
check(abs(pc.rank_correlation(np.arange(5.0), -np.arange(5.0)) + 1.0) < 1e-12, "rank correlation of a reversal is -1")

# Main effects: gM adds two claims per seed in the written block, nothing elsewhere.
rows = []
for reading in ["written", "written+gM+levR", "written+start2+levR", "written+gM+start2"]:
    for seed in range(1, 5):
        rows.append(dict(reading=reading, seed=seed, passed=3 + (2 if "gM" in reading else 0)))
eff = rr.main_effects(rows)["written"]
check(abs(eff["gM"][0] - 2.0) < 1e-12 and eff["gM"][1:] == (8, 8), "gM's main effect is +2 over 8 seeds against 8")
check(abs(eff["levR"][0]) < 1e-12, "levR, balanced against gM, has no effect")
check(np.isnan(rr.main_effects(rows)["clamped"]["gM"][0]), "a block without readings has no effect")

# The sweep file: every damping form's first reading is the plain one, and the fraction is balanced.
sweep = open(os.path.join(root, "configs", "sweeps", "paper-readings.yaml")).read()
names = [line.strip().rstrip(":").rstrip(" {}").rstrip(":") for line in sweep.splitlines()
         if line.startswith("    ") and not line.startswith("      ") and ":" in line]
names = [n for n in names if n.split("+")[0] in rr.DAMPING]
for d in rr.DAMPING:
    block = [n for n in names if n.split("+")[0] == d and all(t in rr.FACTORS for t in n.split("+")[1:])]
    check(len(block) == 8 and block[0] == d, f"{d}: 8 readings in the fraction, the first the plain one")
    counts = [sum(f in n.split("+")[1:] for n in block) for f in rr.FACTORS]
    check(counts == [4] * len(rr.FACTORS), f"{d}: every choice read the other way in 4 of the 8 ({counts})")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("all checks passed")
