#!/usr/bin/python3
"""How far the split method's relaxation could run in parallel without changing its bits.

The sweep relaxes the contacts one by one in list order (sorted by i, then j); each update
reads and writes its two discs. An order that keeps every disc's updates in list order gives
the same bits, so contacts can be grouped into levels: a contact's level is one more than the
last level of either of its discs. Prints the number of levels and the contacts per level, for
the whole list and for windows of consecutive contacts.

  /usr/bin/python3 bench/relaxation_levels.py START.h5 [--window 64]

START.h5: a start file as the benchmark writes them (position, radius; chute_length_m as an
attribute), e.g. /tmp/chute-bench/starts/start-4000.h5. Flow-flow contacts only (bed contacts
touch one movable disc and add no dependency between flow discs).
"""
import argparse

import h5py
import numpy as np
from scipy.spatial import cKDTree


def levels(pairs):
    last, deepest = {}, 0
    for i, j in pairs:
        level = 1 + max(last.get(i, 0), last.get(j, 0))
        last[i] = last[j] = level
        deepest = max(deepest, level)
    return deepest


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("start")
    ap.add_argument("--window", type=int, default=64)
    a = ap.parse_args()
    with h5py.File(a.start, "r") as f:
        x = f["position"][...]
        r = f["radius"][...]
        length = float(f.attrs["chute_length_m"])
    pts = x.copy()
    pts[:, 0] %= length
    tree = cKDTree(pts, boxsize=[length, 1e12])
    reach = 2 * float(np.max(r))
    def touching(a, b):
        dx = (pts[a, 0] - pts[b, 0] + length / 2) % length - length / 2  # the minimum image along x
        return np.hypot(dx, pts[a, 1] - pts[b, 1]) < r[a] + r[b]

    pairs = sorted((min(p), max(p)) for p in tree.query_pairs(reach) if touching(*p))
    whole = levels(pairs)
    print(f"{len(x)} discs, {len(pairs)} touching flow pairs")
    print(f"whole list: {whole} levels, {len(pairs) / whole:.1f} contacts per level")
    depths = [levels(pairs[w:w + a.window]) for w in range(0, len(pairs), a.window)]
    print(f"windows of {a.window}: {np.mean(depths):.1f} levels on average (largest {max(depths)}), "
          f"{a.window / np.mean(depths):.1f} contacts per level")


if __name__ == "__main__":
    main()
