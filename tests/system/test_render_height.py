#!/usr/bin/python3
"""scripts/tools/render's picture height (ctest render_height): the quick scene's lattice falls
and settles into a lower pile; the movie's height follows the typical frame, so the settled pile
fills the picture (the last frame's highest disc top within it, less than a sixth of the picture
empty above it: with the start's height a quarter stood empty) while the start, taller, sets nothing. Read from the --png manifest (frames.json)
against the run's positions (h5py).

usage: test_render_height.py WORKDIR   (CHUTE_BIN: the chute-sim binary)
"""
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("CHUTE_BIN") or os.path.join(REPO, "build", "chute-sim")


def main(work):
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    run, frames = os.path.join(work, "run.h5"), os.path.join(work, "frames")
    subprocess.run([BINARY, "run", os.path.join(REPO, "configs", "quick-smooth-20.yaml"), "-q", "-o", run], check=True)
    subprocess.run([os.path.join(REPO, "scripts", "tools", "render"), run, "--png", frames, "--every", "5", "-q"],
                   check=True)
    y0, y1 = json.load(open(os.path.join(frames, "frames.json")))["y_m"]
    with h5py.File(run, "r") as f:
        pos, radius = f["particles/flow/position/value"], f["particles/flow/radius"][()]
        first, last = (float(np.max(pos[k, :, 1] + radius)) for k in (0, pos.shape[0] - 1))
    problems = []
    if not last < y1:
        problems.append(f"the settled pile's top {last:g} m is above the picture's top {y1:g} m")
    if not (y1 - last) < (y1 - y0) / 6:
        problems.append(f"{y1 - last:g} m of the picture's {y1 - y0:g} m stand empty above the settled pile")
    if not y1 < first:
        problems.append(f"the picture's top {y1:g} m is set by the starting lattice (top {first:g} m)")
    for p in problems:
        print("render_height: " + p, file=sys.stderr)
    print(f"render_height: picture {y0:g} to {y1:g} m; the start's top {first:g} m, the settled pile's {last:g} m")
    print(f"{0 if problems else 1} passed, {1 if problems else 0} failed")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "/tmp/render-height-test"))
