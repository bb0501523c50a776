#!/usr/bin/python3
"""scripts/tools/paraview-snapshot on a machine without a display (ctest paraview_snapshot, label
slow: ParaView comes with `bash scripts/test.sh --slow`): a picture of the quick scene's sidecar
is written at the size asked, with discs drawn in it (many colours, a share of the pixels off the
background), and an output that is the sidecar itself or a folder is refused with exit 4, the
sidecar unchanged.

usage: test_paraview_snapshot.py WORKDIR   (CHUTE_BIN: the chute-sim binary)
"""
import os
import shutil
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("CHUTE_BIN") or os.path.join(REPO, "build", "chute-sim")
SNAPSHOT = os.path.join(REPO, "scripts", "tools", "paraview-snapshot")


def main(work):
    if shutil.which("pvpython") is None:
        print("paraview_snapshot: pvpython not found: bash scripts/install-deps.sh --paraview installs it",
              file=sys.stderr)
        print("0 passed, 1 failed")
        return 1
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    run = os.path.join(work, "run.h5")
    subprocess.run([BINARY, "run", os.path.join(REPO, "configs", "quick-smooth-20.yaml"), "--set",
                    "integration.end_time=1", "-q", "-o", run], check=True)
    xdmf = os.path.join(work, "run.xdmf")
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}   # a compute node's environment
    problems = []
    picture = os.path.join(work, "t.png")
    r = subprocess.run([SNAPSHOT, xdmf, "--time", "0.5", "-o", picture, "--width", "640", "--height", "360"],
                       capture_output=True, text=True, env=env, timeout=300)
    if r.returncode != 0:
        problems.append(f"exit {r.returncode}: {r.stderr.strip()[-1500:]}")
    else:
        import matplotlib.image
        import numpy as np
        image = matplotlib.image.imread(picture)[:, :, :3]
        if image.shape[:2] != (360, 640):
            problems.append(f"the picture is {image.shape[1]} x {image.shape[0]} px, asked 640 x 360")
        colours = len(np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0))
        background = np.median(image.reshape(-1, 3), axis=0)
        drawn = float(np.mean(np.any(np.abs(image - background) > 0.05, axis=2)))
        if colours < 20 or drawn < 0.02:
            problems.append(f"the picture shows little: {colours} colours, {drawn:.1%} of the pixels off the background")
    before = open(xdmf, "rb").read()
    link, folder = os.path.join(work, "link.png"), os.path.join(work, "folder.png")
    os.symlink("run.xdmf", link)   # a .png name for the sidecar itself
    os.makedirs(folder)
    for bad, what in ((link, "a symlink to the sidecar"), (folder, "a folder")):
        r = subprocess.run([SNAPSHOT, xdmf, "--time", "0.5", "-o", bad], capture_output=True, text=True, env=env,
                           timeout=300)
        if r.returncode != 4 or "left as it is" not in r.stderr:
            problems.append(f"-o {what}: exit {r.returncode}, expected 4 ({r.stderr.strip()[-300:]})")
    if not os.path.isdir(folder) or os.listdir(folder):
        problems.append("the folder given as -o changed")
    if open(xdmf, "rb").read() != before:
        problems.append("the sidecar changed")
    for p in problems:
        print("paraview_snapshot: " + p, file=sys.stderr)
    print(f"{0 if problems else 1} passed, {1 if problems else 0} failed")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "/tmp/paraview-snapshot-test"))
