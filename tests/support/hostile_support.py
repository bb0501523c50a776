"""Helpers of the tools' adversarial tests (tests/system/test_sweep_tools.py and the hostile case
of test_sweep_slurm.py): names a shell would misread, a canary that any command substitution
would create, snapshots of what lies outside a sweep's folder, damaged chunks and full disks."""
import contextlib
import hashlib
import json
import os
import shutil
import subprocess

import h5py

import sweep_support as s

# Every character class a shell reads specially, and non-ASCII: a folder named so runs correctly,
# and `touch canary-*` never runs. HOSTILE adds what sbatch reads in a log's path (% and \\):
# the local runners take it, `sweep submit` refuses it.
HOSTILE_SHELL = "a b\"c'd $(touch canary-dollar) `touch canary-tick` ;touch canary-semi; x..y ü"
HOSTILE = HOSTILE_SHELL + " %A\\%%j"


TWO_RUNS = """scene: {scene}
output: {out}
set:
  integration.end_time: {end}
axes:
  seed: [1, 2]
"""


def two_run_sweep(path, scene, out, end=0.3, extra=""):
    """A sweep file of two short runs of a scene; paths written as YAML (JSON) strings, whatever
    they hold."""
    return s.write(path, TWO_RUNS.format(scene=json.dumps(scene), out=json.dumps(out), end=end) + extra)


def hostile_folder(base, name):
    """A folder `name` under `base` holding the quick scene under a hostile name: (folder, scene)."""
    d = os.path.join(base, name)
    os.makedirs(d)
    scene = os.path.join(d, f"scene {HOSTILE}.yaml")
    shutil.copy(s.QUICK, scene)
    return d, scene


def canaries(*roots):
    """Files named canary-* under the roots (and the current folder): any is an injection."""
    found = []
    for root in roots + (os.getcwd(),):
        for d, _, files in os.walk(root):
            found += [os.path.join(d, f) for f in files if f.startswith("canary-")]
    return found


def snapshot(root, leave_out):
    """{path: (size, mtime_ns, mode)} of every file under root but those in the folder
    `leave_out`, and {path: mode} of every folder (whose times change when an entry is made)."""
    seen = {}
    leave_out = os.path.abspath(leave_out)
    for d, dirs, files in os.walk(root):
        dirs[:] = [x for x in dirs if os.path.abspath(os.path.join(d, x)) != leave_out]
        for name in dirs + files:
            p = os.path.join(d, name)
            st = os.lstat(p)
            seen[p] = st.st_mode if name in dirs else (st.st_size, st.st_mtime_ns, st.st_mode)
    return seen


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def flip_chunk_bytes(path, dataset, row):
    """Flips 4 bytes in the middle of the stored chunk of `dataset` that holds `row`."""
    with h5py.File(path, "r") as f:
        d = f[dataset]
        c = d.id.get_chunk_info_by_coord((row,) + (0,) * (d.ndim - 1))
    with open(path, "r+b") as g:
        g.seek(c.byte_offset + c.size // 2)
        b = g.read(4)
        g.seek(c.byte_offset + c.size // 2)
        g.write(bytes(x ^ 0xFF for x in b))


def no_traceback(r, what):
    if "Traceback" in r.stderr or "Traceback" in r.stdout:
        raise AssertionError(f"{what}: a traceback instead of a message\n{r.stderr[-3000:]}")


@contextlib.contextmanager
def tmpfs(path, size):
    """A real small disk (tmpfs) mounted at `path`; None when this machine does not allow it."""
    os.makedirs(path, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", path], capture_output=True, text=True)
    if r.returncode != 0:
        print(f"skipped: cannot mount a tmpfs at {path} ({r.stderr.strip()}; needs root)", flush=True)
        yield None
        return
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", path], capture_output=True)


def fill(folder, leave=0):
    """Fills the disk of `folder` with a file until a write fails, then frees `leave` bytes."""
    filler = os.path.join(folder, "filler")
    with open(filler, "wb", buffering=0) as f:
        block = b"\0" * 65536
        try:
            while f.write(block):
                pass
        except OSError:
            pass
    if leave:
        os.truncate(filler, max(0, os.path.getsize(filler) - leave))
    return filler
