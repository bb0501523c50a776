#!/usr/bin/python3
"""`sweep submit` on a real Slurm (ctest label slurm): a single-node cluster started on this
machine for the test (tests/support/slurm_cluster.py), stopped at the end, also on failure.

  array    six short runs, one made to fail, submitted with --wait: every task ran once as its
           own array task (in two arrays: the test cluster's MaxArraySize is 4), the failed one
           is in the summary with its message, the sweep exits 3,
           and the summary equals the local runner's for the same sweep file (bit for bit but
           for when and where the tasks ran)
  hostile  a sweep file, scene and output folder named with spaces, quotes, $(), backticks, ;
           and non-ASCII (and % and \\ in the file names) submit and run: every task complete, its log where the folder says,
           and no command in a name runs
  requeue  two longer runs, stopped mid-run on Slurm: one by `scancel --signal=TERM --batch`
           (the task requeues itself), one by `scontrol requeue` (Slurm requeues it); both
           resume from their checkpoints and end with the files an uninterrupted run writes

usage: test_sweep_slurm.py WORKDIR [CASE ...]   (CHUTE_BIN: the chute-sim binary)
"""
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
import hostile_support as h  # noqa: E402
import slurm_cluster  # noqa: E402
import sweep_support as s  # noqa: E402

import test_sweep_local as local  # noqa: E402  (the six-run sweep)

WORK = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "/tmp/sweep-slurm-test"
CLUSTER = None

SLURM_SECTION = """slurm:
  time: "00:10:00"
  mem: 200M
  max_parallel: 2
"""


def case_array():
    d = s.fresh_dir(os.path.join(WORK, "array"))
    f = s.write(os.path.join(d, "six.yaml"), local.SIX.format(scene=s.QUICK, out=os.path.join(d, "slurm-out"))
                + SLURM_SECTION)
    slurm_out = os.path.join(d, "slurm-out")
    r = s.sweep("submit", f, "--wait", env=CLUSTER.env())
    local.check_six(slurm_out, r)
    sub = __import__("json").load(open(os.path.join(slurm_out, "slurm", "submitted.json")))
    # the test cluster's MaxArraySize is 4: tasks 0-3 are one array, 4-5 a second with offset 4
    arrays = [(j["job"], j["offset"], j["array"]) for j in sub["array_jobs"]]
    s.check([(o, a) for _, o, a in arrays] == [(0, "0-3%2"), (4, "0-1%2")],
            "two arrays within MaxArraySize, at most max_parallel tasks at once each", str(arrays))
    for x in s.summary_rows(slurm_out):
        i = int(x["index"])
        job, offset, _ = arrays[0] if i < 4 else arrays[1]
        rec = s.record(slurm_out, x["name"])
        s.check(len(rec["attempts"]) == 1, f"task {i} ran once", str(rec))
        s.check(rec["attempts"][0]["slurm_job"] == f"{job}_{i - offset}" and x["slurm_job"] == f"{job}_{i - offset}",
                f"task {i} ran as array task {job}_{i - offset}", str(rec))
    # the same sweep file on the local runner
    local_out = os.path.join(d, "local-out")
    r = s.sweep("run", f, "--out", local_out, "--jobs", 2)
    local.check_six(local_out, r)
    s.same_summaries(slurm_out, local_out)
    # submitted again: nothing left to run but the failure, which is kept
    r = s.sweep("submit", f, "--wait", env=CLUSTER.env())
    s.check_exit(r, 3, "a second submission")
    s.check("0 tasks to submit, 5 complete, 1 failed and kept" in r.stdout, "the second submission runs nothing", r.stdout)
    s.same_summaries(slurm_out, local_out)


def case_hostile():
    base = s.fresh_dir(os.path.join(WORK, "hostile"))
    d, scene = h.hostile_folder(base, h.HOSTILE_SHELL)
    out = os.path.join(d, f"out {h.HOSTILE_SHELL}")
    f = h.two_run_sweep(os.path.join(d, f"sweep {h.HOSTILE}.yaml"), os.path.basename(scene), out,
                        extra=SLURM_SECTION)
    os.chdir(base)
    r = s.sweep("submit", f, "--wait", env=CLUSTER.env())
    s.check_exit(r, 0, "the hostile sweep on Slurm")
    rows = s.summary_rows(out)
    s.check([x["failed"] for x in rows] == ["false", "false"], "every task complete", str(rows))
    job = json.load(open(os.path.join(out, "slurm", "submitted.json")))["array_jobs"][0]["job"]
    for i in (0, 1):
        log = os.path.join(out, "slurm", "logs", f"task-{job}_{i}.out")
        s.check(os.path.isfile(log) and "exit 0, status completed" in open(log, encoding="utf-8").read(),
                f"array task {i}'s log in the hostile folder", str(os.listdir(os.path.dirname(log))))
    s.check(h.canaries(base) == [], "a command in a name ran", str(h.canaries(base)))


LONG = """scene: {scene}
output: {out}
set:
  integration.end_time: 100
axes:
  seed: [1, 2]
slurm:
  mem: 200M
"""


def case_requeue():
    d = s.fresh_dir(os.path.join(WORK, "requeue"))
    out = os.path.join(d, "slurm-out")
    f = s.write(os.path.join(d, "long.yaml"), LONG.format(scene=s.QUICK, out=out))
    r = s.sweep("submit", f, env=CLUSTER.env())
    s.check_exit(r, 0, "submit")
    sub = __import__("json").load(open(os.path.join(out, "slurm", "submitted.json")))
    array = sub["array_jobs"][0]["job"]
    h5 = [os.path.join(out, "runs", f"seed={k}.h5") for k in (1, 2)]

    def both_running():
        jobs = CLUSTER.jobs()
        return all(f"{array}_{i} RUNNING" in jobs for i in (0, 1)) and all(os.path.exists(p) for p in h5)

    s.wait_for(both_running, 60, "both array tasks running with their files")
    time.sleep(1.0)   # well past the first checkpoints (one every 10000 steps, about 40 ms here)
    CLUSTER.run("scancel", "--signal=TERM", "--batch", f"{array}_0")
    CLUSTER.run("scontrol", "requeue", f"{array}_1")
    gather = sub["gather_job"]
    s.wait_for(lambda: not CLUSTER.run("squeue", "-h", "-j", gather, check=False).stdout.strip(), 180,
               "the gather job to end")
    result = __import__("json").load(open(os.path.join(out, "summary", "gather.json")))
    s.check(result["exit_code"] == 0 and result["failed"] == 0, "the gathered sweep: no task failed", str(result))
    for i, how in ((0, "requeued"), (1, "not requeued by the task")):
        rec = s.record(out, f"seed={i + 1}")
        acts = [(a["action"], a["exit_code"], a.get("slurm_restart_count")) for a in rec["attempts"]]
        s.check(acts == [("fresh", 5, 0), ("resume", 0, 1)], f"task {i}: stopped with exit 5, resumed on its restart",
                str(rec))
        s.check(rec["attempts"][0].get("signals_received") == ["SIGTERM"], f"task {i}: the task saw SIGTERM", str(rec))
        s.check(rec["attempts"][0].get("requeue", "").startswith(how), f"task {i}: {how}", str(rec))
        s.check("resumed at step" in open(os.path.join(out, "logs", f"seed={i + 1}.log")).read(),
                f"task {i}: chute-sim resumed from a checkpoint")
    # uninterrupted: the same sweep on the local runner
    local_out = os.path.join(d, "local-out")
    s.check_exit(s.sweep("run", f, "--out", local_out, "--jobs", 2), 0, "the local sweep")
    for k in (1, 2):
        s.same_physics(os.path.join(out, "runs", f"seed={k}.h5"), os.path.join(local_out, "runs", f"seed={k}.h5"))
    s.same_summaries(out, local_out, ignore={"attempts"})


CASES = {"array": case_array, "hostile": case_hostile, "requeue": case_requeue}

if __name__ == "__main__":
    t0 = time.monotonic()
    slurm_cluster.install()
    CLUSTER = slurm_cluster.SlurmCluster(os.path.join(WORK, "cluster"), extra_conf="MaxArraySize=4\n")
    try:
        CLUSTER.start()
        print(f"test cluster up in {time.monotonic() - t0:.1f} s (daemons {CLUSTER.pids})", flush=True)
        code = s.main(CASES, sys.argv[1:])
    except Exception:
        print(CLUSTER.logs())
        raise
    finally:
        CLUSTER.stop()
        print(f"test cluster stopped; {time.monotonic() - t0:.1f} s in all", flush=True)
    sys.exit(code)
