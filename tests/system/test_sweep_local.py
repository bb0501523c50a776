#!/usr/bin/python3
"""The local sweep runner end to end (ctest sweep_local_*): scripts/sweep with a real chute-sim.

  jobs       the same sweep with --jobs 1 (xargs) and --jobs 2 (GNU parallel) gives the same
             summary; the failed task is in it with its exit code and message and the sweep exits
             3 naming its log; a second `sweep run` skips what is done; --rerun-failed reruns it
  sigkill    a sweep killed with SIGKILL (runner, task and chute-sim) is resumed by the next
             `sweep run`, and its run file holds what an uninterrupted run holds
  bad_files  bad sweep files are rejected before any run, naming file, line and key; --jobs 0
             is a usage error; a changed task list is refused once tasks have started

usage: test_sweep_local.py WORKDIR [CASE ...]   (CHUTE_BIN: the chute-sim binary)
"""
import os
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
import sweep_support as s  # noqa: E402

WORK = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "/tmp/sweep-local-test"

# Six short runs of the quick scene; the last one at dt = 1e-3 s, where Gear trips a guard (exit 3).
SIX = """# six short runs, one made to fail
scene: {scene}
output: {out}
set:
  integration.end_time: 2
  chute.length_R: 25        # the quick scene's own: keys with capitals are scene keys too
axes:
  chute.angle_deg: [15, 20, 25, 25, 30, 20]
  seed: [1, 2, 1, 2, 1, 2]
  integration.dt: [5e-5, 5e-5, 5e-5, 5e-5, 5e-5, 1e-3]
combine: zip
"""
FAILING = "angle_deg=20__seed=2__dt=1e-3"


def six(d):
    return s.write(os.path.join(d, "six.yaml"), SIX.format(scene=s.QUICK, out=os.path.join(d, "default-out")))


def check_six(out, r):
    s.check_exit(r, 3, "a sweep with a failed task")
    log = os.path.join(out, "logs", FAILING + ".log")
    s.check(f"1 of 6 tasks failed; logs: {log}" in r.stderr, "the sweep names how many failed and their logs", r.stderr)
    s.check("numerical failure" in open(log).read(), "the failed task's log holds chute-sim's message")
    rows = s.summary_rows(out)
    s.check([x["index"] for x in rows] == [str(i) for i in range(6)], "one row per task, in task order")
    for x in rows:
        if x["name"] == FAILING:
            s.check(x["failed"] == "true" and x["status"] == "numerical_failure" and x["exit_code"] == "3",
                    "the failed task's row", str(x))
            s.check("guard" in x["message"] and "integration.dt" in x["message"], "the failure message", x["message"])
            s.check(int(x["last_step"]) > 0 and float(x["wall_s"]) > 0 and x["host"], "last step, wall time, host", str(x))
        else:
            s.check(x["failed"] == "false" and x["status"] == "completed" and x["exit_code"] == "0" and not x["message"],
                    "a complete task's row", str(x))
            s.check(x["last_step"] == "40000" and float(x["mean_vx"]) < 0, "a complete task's observables", str(x))
        s.check(len(s.record(out, x["name"])["attempts"]) == 1, f"task {x['index']} ran once")
    units = open(os.path.join(out, "summary", "summary.units.csv")).read().splitlines()
    header = open(os.path.join(out, "summary", "summary.csv")).readline().strip()
    s.check(len(units) == 2 and units[0] == header, "the units sidecar has the summary's header and one row")
    unit = dict(zip(units[0].split(","), units[1].split(",")))
    s.check(unit["mean_vx"] == "m/s" and unit["T_end"] == "J" and unit["chute.angle_deg"] == "degrees"
            and unit["wall_s"] == "s", "units of the columns", units[1])
    import h5py
    with h5py.File(os.path.join(out, "summary", "summary.h5")) as f:
        s.check(f["summary/mean_vx"].attrs["units"] == "m/s", "summary.h5: units attribute")
        s.check(f.attrs["sweep_yaml"].startswith("# six short runs"), "summary.h5 keeps the sweep file")
        s.check(list(f["summary/failed"][()]) == [False] * 5 + [True], "summary.h5: failed column")
    s.check(os.path.getsize(os.path.join(out, "summary", "velocity_vs_angle.png")) > 1000, "the velocity plot")


def case_jobs():
    d = s.fresh_dir(os.path.join(WORK, "jobs"))
    f = six(d)
    a, b = os.path.join(d, "a"), os.path.join(d, "b")
    r1 = s.sweep("run", f, "--out", a, "--jobs", 1, "--launcher", "xargs")
    check_six(a, r1)
    s.check(".tmp-" not in r1.stdout, "the gather names the files it wrote, not their temporary names", r1.stdout)
    launcher = "parallel" if subprocess.run(["which", "parallel"], capture_output=True).returncode == 0 else "xargs"
    s.check(launcher == "parallel", "GNU parallel is installed (scripts/install-deps.sh)")
    r2 = s.sweep("run", f, "--out", b, "--jobs", 2, "--launcher", launcher)
    check_six(b, r2)
    s.same_summaries(a, b)
    # the task list is the same bytes from every expansion, and one a second expansion keeps
    s.check(open(os.path.join(a, "tasks.tsv")).read() == open(os.path.join(b, "tasks.tsv")).read(),
            "the same task list in both folders")
    # again: nothing is rerun, the failure is kept
    before = {x["name"]: s.record(a, x["name"]) for x in s.summary_rows(a)}
    r3 = s.sweep("run", f, "--out", a, "--jobs", 2)
    s.check_exit(r3, 3, "a second run with the failure kept")
    s.check("0 tasks to run, 5 complete, 1 failed and kept" in r3.stdout, "the second run runs nothing", r3.stdout)
    s.check(all(s.record(a, n) == rec for n, rec in before.items()), "records unchanged by the second run")
    st = s.sweep("status", f, "--out", a)
    s.check_exit(st, 3, "status with a failed task")
    s.check("5 complete, 1 failed" in st.stdout, "status counts", st.stdout)
    # --rerun-failed runs the failed one again (and it fails again: same physics)
    r4 = s.sweep("run", f, "--out", a, "--jobs", 2, "--rerun-failed")
    s.check_exit(r4, 3, "the failed task rerun")
    rec = s.record(a, FAILING)
    s.check([x["action"] for x in rec["attempts"]] == ["fresh", "rerun"], "--rerun-failed reran it", str(rec))
    s.check(all(s.record(a, n) == before[n] for n in before if n != FAILING), "the complete tasks were not rerun")
    s.same_summaries(a, b)


QUICK_LONG = """scene: {scene}
output: {out}
set:
  integration.end_time: 100
axes:
  seed: [3]
"""


def case_sigkill():
    d = s.fresh_dir(os.path.join(WORK, "sigkill"))
    out = os.path.join(d, "out")
    f = s.write(os.path.join(d, "long.yaml"), QUICK_LONG.format(scene=s.QUICK, out=out))
    h5 = os.path.join(out, "runs", "seed=3.h5")
    env = dict(os.environ, CHUTE_BIN=s.binary())
    p = subprocess.Popen(["/usr/bin/python3", s.SWEEP, "run", f, "--jobs", "1"], env=env, start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    s.wait_for(lambda: os.path.exists(h5), 30, "the run file")
    time.sleep(1.5)   # well past the first checkpoints (one every 10000 steps, about 40 ms here)
    s.check(p.poll() is None, "the sweep still runs when it is killed", p.stdout.read() if p.poll() is not None else "")
    # SIGKILL to the task (scripts/sweep task) and its chute-sim: neither can write a word more
    task_pid = s.record(out, "seed=3")["attempts"][0]["pid"]
    with open(f"/proc/{task_pid}/task/{task_pid}/children") as c:
        sim_pids = [int(x) for x in c.read().split()]
    s.check(len(sim_pids) == 1, "the task runs one chute-sim", str(sim_pids))
    os.kill(task_pid, signal.SIGKILL)
    os.kill(sim_pids[0], signal.SIGKILL)
    text = p.communicate(timeout=120)[0]
    s.check(p.returncode == 3 and "1 of 1 tasks failed" in text, "the killed sweep reports the task failed", text)
    s.check(s.sweep("status", f).stdout.count("1 interrupted") == 1, "status: interrupted")
    rec = s.record(out, "seed=3")
    s.check(len(rec["attempts"]) == 1 and rec["attempts"][0]["end"] is None, "the killed attempt never ended", str(rec))
    r = s.sweep("run", f, "--jobs", "1")
    s.check_exit(r, 0, "the next sweep run")
    rec = s.record(out, "seed=3")
    s.check([a["action"] for a in rec["attempts"]] == ["fresh", "resume"] and rec["attempts"][1]["exit_code"] == 0,
            "the next sweep run resumed the killed task", str(rec))
    log = open(os.path.join(out, "logs", "seed=3.log")).read()
    s.check("resumed at step" in log, "chute-sim resumed from a checkpoint", log)
    ref = os.path.join(d, "reference.h5")
    rr = subprocess.run([s.binary(), "run", s.QUICK, "--set", "integration.end_time=100", "--set", "seed=3",
                         "-q", "-o", ref], capture_output=True, text=True)
    s.check(rr.returncode == 0, "the uninterrupted reference run", rr.stderr)
    s.same_physics(h5, ref)
    row = s.summary_rows(out)[0]
    s.check(row["failed"] == "false" and row["attempts"] == "2", "the summary row of the resumed task", str(row))


BAD = [
    # (what, sweep file text, line, the words the message must hold)
    ("an unknown top-level key", "scene: {scene}\noutput: {out}\naxis:\n  seed: 1..2\n", 3,
     ["axis", "unknown key", "did you mean 'axes'"]),
    ("an unknown scene key", "scene: {scene}\noutput: {out}\naxes:\n  chute.angel_deg: [10, 20]\n", 4,
     ["chute.angel_deg", "did you mean 'chute.angle_deg'"]),
    ("an angle out of range (chute-sim check)", "scene: {scene}\noutput: {out}\naxes:\n  seed: 1..2\n"
     "  chute.angle_deg: [20, 95]\n", 5, ["chute.angle_deg=95", "out of range", "-90 < angle_deg < 90", "nothing was run"]),
    ("a value off the grid", "scene: {scene}\noutput: {out}\naxes:\n  chute.angle_deg: [10, 12.5, ..., 31]\n", 4,
     ["axes.chute.angle_deg", "not on the grid"]),
    ("an empty range", "scene: {scene}\noutput: {out}\naxes:\n  seed: 8..1\n", 4, ["axes.seed", "empty"]),
    ("zip of unequal axes", "scene: {scene}\noutput: {out}\naxes:\n  seed: 1..3\n  chute.angle_deg: [10, 20]\n"
     "combine: zip\n", 5, ["axes.chute.angle_deg", "has 2 values", "zip"]),
    ("a bad combine", "scene: {scene}\noutput: {out}\naxes:\n  seed: 1..3\ncombine: cross\n", 5,
     ["combine", "valid: product, zip"]),
    ("a key twice", "scene: {scene}\noutput: {out}\nset:\n  seed: 4\naxes:\n  seed: 1..3\n", 6,
     ["axes.seed", "already given on line 4"]),
    ("a bad Slurm memory", "scene: {scene}\noutput: {out}\naxes:\n  seed: 1..3\nslurm:\n  mem: lots\n", 6,
     ["slurm.mem", "valid"]),
    ("a missing scene", "scene: nowhere.yaml\noutput: {out}\naxes:\n  seed: 1..3\n", 1, ["scene", "no such file"]),
    ("a name template with an unknown field", "scene: {scene}\noutput: {out}\naxes:\n  seed: 1..3\n"
     "name: 'a{{angle}}'\n", 5, ["name", "{{angle}}", "valid: {{seed}}"]),
]


def case_bad_files():
    d = s.fresh_dir(os.path.join(WORK, "bad"))
    for i, (what, text, line, words) in enumerate(BAD):
        out = os.path.join(d, f"out{i}")
        f = s.write(os.path.join(d, f"bad{i}.yaml"), text.format(scene=s.QUICK, out=out))
        r = s.sweep("run", f, "--jobs", 2)
        s.check_exit(r, 2, what)
        s.check(f"{f}:{line}:" in r.stderr, f"{what}: the message names the file and line {line}", r.stderr)
        for w in words:
            w = w.replace("{{", "{").replace("}}", "}")
            s.check(w in r.stderr, f"{what}: the message says '{w}'", r.stderr)
        s.check(not os.path.exists(os.path.join(out, "runs")) and not os.path.exists(os.path.join(out, "tasks.tsv")),
                f"{what}: nothing was run")
    for jobs in ("0", "-2", "two"):
        r = s.sweep("run", six(d), "--jobs", jobs)
        s.check_exit(r, 1, f"--jobs {jobs}")
        s.check("valid: an integer >= 1" in r.stderr, f"--jobs {jobs}: the valid range", r.stderr)
    # a task list that changes after tasks have started is refused; before, it is replaced
    out = os.path.join(d, "changed")
    f = s.write(os.path.join(d, "changed.yaml"), "scene: {}\noutput: {}\nset:\n  integration.end_time: 0.5\n"
                "axes:\n  seed: 1..2\n".format(s.QUICK, out))
    s.check_exit(s.sweep("expand", f, "-q"), 0, "expand")
    first = open(os.path.join(out, "tasks.tsv")).read()
    s.write(f, open(f).read() + "slurm:\n  time: '02:00:00'\n")
    s.check_exit(s.sweep("expand", f, "-q"), 0, "expand after a change outside the axes")
    s.check(open(os.path.join(out, "tasks.tsv")).read() == first, "re-expansion gives the same bytes")
    s.check_exit(s.sweep("run", f, "--jobs", 2), 0, "the sweep")
    s.write(f, open(f).read().replace("1..2", "0..2"))
    r = s.sweep("run", f, "--jobs", 2)
    s.check_exit(r, 4, "a changed task list after the tasks started")
    s.check("no longer gives the task list" in r.stderr and "new output folder" in r.stderr, "the refusal", r.stderr)
    s.check(open(os.path.join(out, "tasks.tsv")).read() == first, "the task list is kept")
    r = s.sweep("task", f, 0)
    s.check_exit(r, 4, "a task of a changed sweep file")


CASES = {"jobs": case_jobs, "sigkill": case_sigkill, "bad_files": case_bad_files}

if __name__ == "__main__":
    sys.exit(s.main(CASES, sys.argv[1:]))
