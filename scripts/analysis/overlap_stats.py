"""Overlap statistics of chute-sim output files: for each file, the mean overlap of all
touching pairs (flow-flow and flow-bed) in the last frame, and the largest overlap over all
frames, both in units of R. Also the flow's median and top height in the last frame.

usage: /usr/bin/python3 scripts/analysis/overlap_stats.py OUT.h5 [OUT.h5 ...]
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import chute_data as cd  # noqa: E402


def overlaps(pos, radius, bed_pos, bed_radius, length):
    dx = pos[:, None, 0] - pos[None, :, 0]
    dx -= length * np.round(dx / length)
    dy = pos[:, None, 1] - pos[None, :, 1]
    reach = radius[:, None] + radius[None, :]
    ov = reach - np.hypot(dx, dy)
    iu = np.triu_indices(len(pos), 1)
    flow = ov[iu]
    if len(bed_pos):
        bx = pos[:, None, 0] - bed_pos[None, :, 0]
        bx -= length * np.round(bx / length)
        by = pos[:, None, 1] - bed_pos[None, :, 1]
        bed = (radius[:, None] + bed_radius[None, :] - np.hypot(bx, by)).ravel()
        flow = np.concatenate([flow, bed])
    return flow[flow > 0]


print(f"{'file':40s} {'R/m':>6s} {'mean xi/R':>10s} {'max xi/R':>9s} {'median h/m':>11s} {'top h/m':>8s}")
for path in sys.argv[1:]:
    r = cd.Run(path)
    radius, length, bed_pos, bed_radius = r.radius, r.box_length, r.bed_pos, r.bed_radius
    R = float(np.median(radius))
    worst = 0.0
    for k in range(len(r.traj_time)):
        ov = overlaps(r.trajectory("position", k), radius, bed_pos, bed_radius, length)
        if len(ov):
            worst = max(worst, float(ov.max()) / R)
    last = r.trajectory("position", len(r.traj_time) - 1)
    ov = overlaps(last, radius, bed_pos, bed_radius, length)
    print(f"{path:40s} {R:6.3g} {ov.mean() / R:10.3f} {worst:9.3f} {np.median(last[:, 1]):11.1f} {last[:, 1].max():8.1f}")
