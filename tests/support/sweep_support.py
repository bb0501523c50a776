"""Helpers of the sweep tests (tests/system/test_sweep_local.py, test_sweep_slurm.py): running
scripts/sweep, reading its summaries and records, comparing runs, and a small case runner."""
import csv
import json
import os
import shutil
import subprocess
import sys
import time
import traceback


REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "scripts", "tools"))
import h5same  # noqa: E402
SWEEP = os.path.join(REPO, "scripts", "sweep")
QUICK = os.path.join(REPO, "configs", "quick-smooth-20.yaml")
# What differs between two executions of the same task by nature: when and where it ran.
RUN_COLUMNS = {"wall_s", "host", "slurm_job"}


def binary():
    return os.environ.get("CHUTE_BIN") or os.path.join(REPO, "build", "chute-sim")


def sweep(*args, env=None, timeout=600):
    """scripts/sweep ARGS; the CompletedProcess, its output kept."""
    e = dict(os.environ, CHUTE_BIN=binary())
    e.update(env or {})
    return subprocess.run(["/usr/bin/python3", SWEEP] + [str(a) for a in args], capture_output=True, text=True,
                          env=e, timeout=timeout)


def fresh_dir(path):
    shutil.rmtree(path, ignore_errors=True)
    os.makedirs(path)
    return path


def write(path, text):
    with open(path, "w") as f:
        f.write(text)
    return path


def summary_rows(out):
    with open(os.path.join(out, "summary", "summary.csv"), newline="") as f:
        return list(csv.DictReader(f))


def record(out, name):
    with open(os.path.join(out, "records", name + ".json")) as f:
        return json.load(f)


def check(cond, what, detail=""):
    if not cond:
        raise AssertionError(what + (f"\n{detail}" if detail else ""))


def check_exit(r, code, what):
    check(r.returncode == code, f"{what}: exit {r.returncode}, expected {code}",
          f"--- stdout\n{r.stdout}\n--- stderr\n{r.stderr}")


def same_summaries(a, b, ignore=()):
    """Two sweep folders' summaries agree in every column but when and where the tasks ran (and
    `ignore`): the CSV text, and summary.h5 whole (h5same: objects, types, shapes, attributes, bits)."""
    skip = RUN_COLUMNS | set(ignore)
    ra, rb = summary_rows(a), summary_rows(b)
    check(len(ra) == len(rb), f"{len(ra)} rows in {a}, {len(rb)} in {b}")
    check(list(ra[0].keys()) == list(rb[0].keys()), "the summaries have different columns")
    for x, y in zip(ra, rb):
        for c in x:
            if c not in skip:
                check(x[c] == y[c], f"task {x['index']}: column {c} is {x[c]!r} in {a} but {y[c]!r} in {b}")
    differences = h5same.same_files(os.path.join(a, "summary", "summary.h5"), os.path.join(b, "summary", "summary.h5"),
                                    ["/"], excluded_paths=[f"/summary/{c}" for c in sorted(skip)])
    check(not differences, "summary.h5 differs beyond the columns of when and where tasks ran", "\n".join(differences))


def same_physics(a, b):
    """Two run files hold the same particles and observables: objects, shapes and bits (h5same)."""
    differences = h5same.same_files(a, b, ["/particles", "/observables"])
    check(not differences, f"{a} and {b} differ", "\n".join(differences))


def wait_for(cond, timeout, what, poll=0.2):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def main(cases, argv):
    """Runs the named cases (all without names); prints 'N passed, N failed'."""
    names = argv[1:] or list(cases)
    failed = 0
    for name in names:
        t0 = time.monotonic()
        try:
            cases[name]()
            print(f"PASS {name} ({time.monotonic() - t0:.1f} s)", flush=True)
        except Exception:  # noqa: BLE001 (report every failure, then exit 1)
            failed += 1
            print(f"FAIL {name} ({time.monotonic() - t0:.1f} s)", flush=True)
            traceback.print_exc()
    print(f"{len(names) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit("a helper module; run tests/system/test_sweep_local.py or test_sweep_slurm.py")
