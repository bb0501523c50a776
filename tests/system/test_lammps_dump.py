#!/usr/bin/python3
"""LAMMPS itself reads `chute-sim export --format lammps-dump` (ctest lammps_reads_dump): Debian's
`lmp` (package lammps, from scripts/install-deps.sh) reads every frame with read_dump and the
whole file with rerun, and what it holds equals the run's HDF5 file read by h5py: the atom count
(flowing and bed discs), the box, the ids, the positions and velocities bit for bit (written back
by LAMMPS with 17 significant digits) and the step of every frame.

usage: test_lammps_dump.py WORKDIR   (CHUTE_BIN: the chute-sim binary)
"""
import os
import re
import shutil
import subprocess
import sys

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "support"))
from run_files import complete_frames  # noqa: E402

REPO = os.path.dirname(os.path.dirname(HERE))
BINARY = os.environ.get("CHUTE_BIN") or os.path.join(REPO, "build", "chute-sim")

# The box is replaced by the dump's (box yes); atoms are created as the dump lists them (add yes).
DECK_HEAD = """units si
dimension 2
atom_style sphere
boundary p f p
region box block 0 1 -1 1 -0.5 0.5
create_box 2 box
"""
READ = DECK_HEAD + """read_dump {dump} {step} x y vx vy box yes add yes
print "atoms $(atoms) box $(xlo:%.17g) $(xhi:%.17g) $(ylo:%.17g) $(yhi:%.17g)"
write_dump all custom {out} id x y vx vy modify format float %.17g sort id
"""
RERUN = DECK_HEAD + """pair_style zero 1.0
pair_coeff * *
thermo_style custom step atoms
thermo 1
rerun {dump} dump x y vx vy box yes add yes
"""


def lmp(deck, work, name):
    path = os.path.join(work, name)
    with open(path, "w") as f:
        f.write(deck)
    r = subprocess.run(["lmp", "-in", path, "-log", "none", "-echo", "none"], capture_output=True, text=True, cwd=work)
    if r.returncode != 0 or "ERROR" in r.stdout:
        raise AssertionError(f"LAMMPS rejected {name} (exit {r.returncode}):\n{r.stdout[-3000:]}{r.stderr[-2000:]}")
    return r.stdout


def dumped_rows(path):
    with open(path) as f:
        lines = f.read().splitlines()
    start = lines.index("ITEM: ATOMS id x y vx vy") + 1
    return np.array([[float(w) for w in ln.split()] for ln in lines[start:]])


def main(work):
    if shutil.which("lmp") is None:
        print("lmp not found: Debian's lammps package (bash scripts/install-deps.sh installs it)", file=sys.stderr)
        return 1
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    run, dump = os.path.join(work, "run.h5"), os.path.join(work, "run.lammpstrj")
    quick = os.path.join(REPO, "configs", "quick-smooth-20.yaml")
    for cmd in ([BINARY, "run", quick, "--set", "integration.end_time=0.5", "-q", "-o", run],
                [BINARY, "export", run, "--format", "lammps-dump", "-q", "-o", dump]):
        subprocess.run(cmd, check=True)
    problems = []

    def expect(ok, what):
        if not ok:
            problems.append(what)

    with h5py.File(run, "r") as f:
        frames = complete_frames(f)
        pos, vel = f["particles/flow/position/value"], f["particles/flow/velocity/value"]
        steps = f["particles/flow/position/step"][:frames]
        bed = f["particles/bed/position"][()]
        n, nbed = pos.shape[1], bed.shape[0]
        length = float(f["parameters"].attrs["chute_length_m"])
        header = open(dump).read().split("ITEM: ATOMS", 1)[0].splitlines()
        box_y = [float(w) for w in header[header.index("ITEM: BOX BOUNDS pp ff pp") + 2].split()]
        expect(frames > 2, f"only {frames} frames to read")
        for k in range(frames):
            out = os.path.join(work, f"frame{k}.dump")
            text = lmp(READ.format(dump=dump, step=int(steps[k]), out=out), work, f"in.read{k}")
            m = re.search(r"^atoms (\d+) box (\S+) (\S+) (\S+) (\S+)$", text, re.M)
            expect(m is not None, f"frame {k}: LAMMPS printed no atom count")
            if m is None:
                continue
            expect(int(m.group(1)) == n + nbed, f"frame {k}: LAMMPS holds {m.group(1)} atoms, the run {n} + {nbed}")
            box = [float(m.group(i)) for i in range(2, 6)]
            expect(box == [0.0, length] + box_y, f"frame {k}: box {box}, the dump's [0, {length}] x {box_y}")
            rows = dumped_rows(out)
            expect(np.array_equal(rows[:, 0], np.arange(1, n + nbed + 1)), f"frame {k}: ids are not 1 .. N+Nbed")
            want = np.concatenate([np.hstack([pos[k], vel[k]]), np.hstack([bed, np.zeros_like(bed)])])
            expect(np.array_equal(rows[:, 1:], want),
                   f"frame {k}: positions or velocities differ (largest by {np.max(np.abs(rows[:, 1:] - want)):g})")
    text = lmp(RERUN.format(dump=dump), work, "in.rerun")
    table = re.search(r"^\s*Step\s+Atoms\s*\n((?:\s*\d+\s+\d+\s*\n)+)", text, re.M)
    expect(table is not None, "rerun printed no thermo table")
    if table is not None:
        read = [tuple(int(w) for w in ln.split()) for ln in table.group(1).splitlines()]
        expect(read == [(int(s), n + nbed) for s in steps], f"rerun read {read}, the run's frames are steps "
                                                             f"{list(steps)} of {n + nbed} atoms")
    for p in problems:
        print("lammps_dump: " + p, file=sys.stderr)
    if problems:
        print("0 passed, 1 failed")
        return 1
    print(f"lammps_dump: LAMMPS read {frames} frames of {n} + {nbed} discs (read_dump of each, rerun of all): atom "
          f"count, box, ids, positions and velocities equal the HDF5 file")
    print("1 passed, 0 failed")
    return 0


if __name__ == "__main__":
    sys.exit(main(os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "/tmp/lammps-dump-test"))
