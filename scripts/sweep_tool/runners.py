"""The runners: local (GNU parallel, or xargs -P where parallel is missing) and Slurm (a job
array and a gather job that depends on it). Both run `scripts/sweep task FILE INDEX` and nothing
else, so a sweep gives the same files whichever way it ran."""
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import time

from . import gather as gather_mod
from . import prepare, spec, task as task_mod

SWEEP = os.path.join(prepare.REPO, "scripts", "sweep")
PYTHON = "/usr/bin/python3"


def task_command(sweep_path, output, rerun_failed=False):
    """The per-task command, without its index."""
    cmd = [PYTHON, SWEEP, "task", os.path.abspath(sweep_path), "--out", output]
    if rerun_failed:
        cmd.append("--rerun-failed")
    return cmd


def pending(sweep, tasks, rerun_failed):
    """(tasks to run, complete, failed and kept) by the state of their files."""
    todo, done, kept = [], 0, 0
    for t in tasks:
        st = task_mod.file_status(task_mod.paths(sweep, t)["h5"])
        if st in task_mod.DONE:
            done += 1
        elif st == "numerical_failure" and not rerun_failed:
            kept += 1
        else:
            todo.append(t)
    return todo, done, kept


def run_local(sweep, tasks, jobs, rerun_failed=False, launcher="auto"):
    """Runs the tasks that need it, `jobs` at a time, through GNU parallel or xargs."""
    todo, done, kept = pending(sweep, tasks, rerun_failed)
    if launcher == "auto":
        launcher = "parallel" if shutil.which("parallel") else "xargs"
    print(f"sweep: {len(todo)} tasks to run, {done} complete, {kept} failed and kept"
          f"{' (--rerun-failed runs them again)' if kept else ''}; {jobs} at a time through {launcher}", flush=True)
    if not todo:
        return
    cmd = task_command(sweep.path, sweep.output, rerun_failed)
    if launcher == "parallel":
        # GNU parallel hands its command to a shell: --quote makes each word of it one argument,
        # whatever its characters (the sweep file's path and the output folder are the user's).
        argv = ["parallel", "--will-cite", "--quote", "--jobs", str(jobs), "--halt", "never",
                "--line-buffer"] + cmd + ["{}"]
    else:
        argv = ["xargs", "-P", str(jobs), "-n", "1"] + cmd
    stdin = "".join(f"{t.index}\n" for t in todo)
    t0 = time.monotonic()
    # Ctrl-C reaches the launcher and the tasks (their chute-sims checkpoint and exit 5); this
    # process waits for them and gathers what there is, rather than leaving them behind.
    interrupted = []
    old = {s_: signal.signal(s_, lambda n, _f: interrupted.append(n)) for s_ in (signal.SIGINT, signal.SIGTERM)}
    try:
        env = dict(os.environ, PARALLEL_SHELL="/bin/sh")   # the shell --quote quotes for
        proc = subprocess.Popen(argv, stdin=subprocess.PIPE, text=True, env=env)
        proc.stdin.write(stdin)
        proc.stdin.close()
        while True:
            try:
                proc.wait()
                break
            except InterruptedError:
                continue
        if signal.SIGTERM in interrupted and proc.returncode is None:
            proc.terminate()
    finally:
        for s_, h in old.items():
            signal.signal(s_, h)
    r = proc
    if r.returncode in (126, 127) or r.returncode < 0:
        prepare.stderr(f"sweep: {launcher} could not run the tasks (exit {r.returncode})")
    print(f"sweep: tasks ran in {time.monotonic() - t0:.1f} s of wall time"
          + (" (interrupted: the same command resumes them)" if interrupted else ""), flush=True)


# ---- Slurm

def _compact(indices):
    """0,1,2,5,7,8 -> '0-2,5,7-8'."""
    out, start, prev = [], None, None
    for i in indices:
        if start is None:
            start = prev = i
        elif i == prev + 1:
            prev = i
        else:
            out.append(f"{start}-{prev}" if prev > start else str(start))
            start = prev = i
    if start is not None:
        out.append(f"{start}-{prev}" if prev > start else str(start))
    return ",".join(out)


def max_array_size():
    r = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True)
    m = re.search(r"^MaxArraySize\s*=\s*(\d+)", r.stdout, re.M)
    return int(m.group(1)) if m else 1001


# sbatch's --output reads '%' as the start of a replacement symbol and a backslash as "no
# replacement symbols" anywhere in the path (Slurm 22.05 applies them to the whole path,
# the job's folder included): a sweep folder holding either would scatter or merge the logs.
SLURM_PATH_SPECIALS = "%\\"


def check_submittable(sweep):
    """Refuses, before anything is written, an output folder whose logs Slurm would misname."""
    bad = sorted({c for c in sweep.output if c in SLURM_PATH_SPECIALS})
    if bad:
        raise spec.SweepError(sweep.path, 0, "output",
                              f"the output folder {sweep.output} holds {' and '.join(repr(c) for c in bad)}, which "
                              f"sbatch reads as file-name patterns in a log's path; valid for sweep submit: a "
                              f"folder without % or \\ (sweep run takes it as it is)")


def slurm_scripts(sweep, options, rerun_failed):
    """The array script and the gather script (text). Every user string in them is quoted for
    the shell or is a value the sweep file's checks allow (times, sizes, integers, a partition
    name); paths and free-form sbatch options go on sbatch's command line (slurm_submit_args)."""
    out = sweep.output
    binary = prepare.chute_binary()
    name = re.sub(r"[^A-Za-z0-9._-]", "_", os.path.splitext(os.path.basename(sweep.path))[0])
    common = [f"#SBATCH --partition={options['partition']}"] if options["partition"] else []
    task_cmd = shlex.join(task_command(sweep.path, out, rerun_failed))
    array = "\n".join([
        "#!/bin/bash",
        "# chute-sim sweep: array task i runs task i + SWEEP_TASK_OFFSET of the sweep's tasks.tsv.",
        "# Written by scripts/sweep submit, which gives sbatch the log file and the further options;",
        "# submit again rather than edit it.",
        f"#SBATCH --job-name=sweep-{name}",
        "#SBATCH --open-mode=append",
        "#SBATCH --requeue",
        f"#SBATCH --time={options['time']}",
        f"#SBATCH --mem={options['mem']}",
        "#SBATCH --ntasks=1",
        f"#SBATCH --cpus-per-task={options['cpus_per_task']}",
        # SIGTERM to the batch shell (this script, exec'd into the task) before the time limit:
        # chute-sim checkpoints, exits 5, and the task requeues itself to resume.
        f"#SBATCH --signal=B:TERM@{options['signal_before_s']}",
    ] + common + [
        f"export CHUTE_BIN={shlex.quote(binary)}",
        "export SWEEP_REQUEUE_ON_TERM=1   # a task stopped by SIGTERM requeues itself to resume",
        f'exec {task_cmd} "$((SLURM_ARRAY_TASK_ID + ${{SWEEP_TASK_OFFSET:-0}}))"',
        ""])
    gather = "\n".join([
        "#!/bin/bash",
        "# chute-sim sweep: the summary, once every array task has ended. Written by scripts/sweep submit.",
        f"#SBATCH --job-name=sweep-{name}-gather",
        f"#SBATCH --time={options['gather_time']}",
        f"#SBATCH --mem={options['gather_mem']}",
        "#SBATCH --ntasks=1",
    ] + common + [
        f"export CHUTE_BIN={shlex.quote(binary)}",
        f"exec {shlex.join([PYTHON, SWEEP, 'gather', os.path.abspath(sweep.path), '--out', out])}",
        ""])
    return array, gather


def slurm_submit_args(sweep, options, log_name):
    """sbatch's options that hold paths or free-form text: as separate arguments, never parsed
    by a shell or by sbatch's reading of #SBATCH lines."""
    return [f"--output={os.path.join(sweep.output, 'slurm', 'logs', log_name)}"] + list(options["options"])


def _sbatch(args):
    r = subprocess.run(["sbatch", "--parsable"] + args, capture_output=True, text=True)
    if r.returncode != 0:
        raise prepare.SweepStateError(f"sbatch {' '.join(args)} failed (exit {r.returncode}): {r.stderr.strip()}")
    return r.stdout.strip().split(";")[0]


def submit(sweep, tasks, options, rerun_failed=False, dry_run=False):
    """Writes OUT/slurm/{array,gather}.sbatch and submits them; returns the submission (dict)."""
    for tool in ("sbatch", "scontrol", "squeue"):
        if not dry_run and shutil.which(tool) is None:
            raise prepare.SweepStateError(f"{tool} not found: `sweep submit` needs the Slurm client commands "
                                          f"(Debian: slurm-client); `sweep run` runs the sweep on this machine")
    todo, done, kept = pending(sweep, tasks, rerun_failed)
    slurm_dir = os.path.join(sweep.output, "slurm")
    os.makedirs(os.path.join(slurm_dir, "logs"), exist_ok=True)
    array, gather = slurm_scripts(sweep, options, rerun_failed)
    array_path, gather_path = os.path.join(slurm_dir, "array.sbatch"), os.path.join(slurm_dir, "gather.sbatch")
    for path, text in ((array_path, array), (gather_path, gather)):
        prepare._atomic_write(path, text)
        os.chmod(path, 0o755)
    size = max_array_size() if not dry_run else 1001
    chunks = {}
    for t in todo:
        chunks.setdefault(t.index // size, []).append(t.index)
    submission = {"tasks": len(tasks), "to_run": len(todo), "complete": done, "failed_kept": kept,
                  "array_jobs": [], "gather_job": None, "time": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    print(f"sweep: {len(todo)} tasks to submit, {done} complete, {kept} failed and kept"
          f"{' (--rerun-failed runs them again)' if kept else ''}; scripts in {slurm_dir}", flush=True)
    if not dry_run:
        try:   # the gather job writes it anew; `sweep submit --wait` reads it
            os.remove(os.path.join(sweep.output, "summary", "gather.json"))
        except FileNotFoundError:
            pass
    for c, indices in sorted(chunks.items()):
        offset = c * size
        spec_ = _compact([i - offset for i in indices]) + f"%{options['max_parallel']}"
        args = ([f"--array={spec_}", f"--export=ALL,SWEEP_TASK_OFFSET={offset}"]
                + slurm_submit_args(sweep, options, "task-%A_%a.out") + [array_path])
        if dry_run:
            print("sbatch", shlex.join(args))
            continue
        job = _sbatch(args)
        submission["array_jobs"].append({"job": job, "offset": offset, "array": spec_})
        print(f"sweep: submitted array job {job} (--array={spec_}, task index = array index + {offset})", flush=True)
    deps = ":".join(j["job"] for j in submission["array_jobs"])
    args = (([f"--dependency=afterany:{deps}"] if deps else []) + slurm_submit_args(sweep, options, "gather-%j.out")
            + [gather_path])
    if dry_run:
        print("sbatch", shlex.join(args))
        return submission
    submission["gather_job"] = _sbatch(args)
    print(f"sweep: submitted gather job {submission['gather_job']}"
          f"{' (after array job ' + deps.replace(':', ', ') + ')' if deps else ''}; "
          f"summary in {os.path.join(sweep.output, 'summary')}", flush=True)
    prepare._atomic_write(os.path.join(slurm_dir, "submitted.json"), json.dumps(submission, indent=1) + "\n")
    return submission


def _job_state(job):
    r = subprocess.run(["squeue", "-h", "-r", "-j", job, "-o", "%T"], capture_output=True, text=True)
    return r.stdout.split() if r.returncode == 0 else []


def wait(sweep, submission, poll_s=2.0):
    """Waits until the gather job has ended; returns the gather's exit code (from
    OUT/summary/gather.json), or 4 when it left none."""
    gid = submission["gather_job"]
    last = None
    while True:
        states = _job_state(gid)
        if not states:
            break
        arrays = []
        for j in submission["array_jobs"]:
            arrays += _job_state(j["job"])
        line = f"gather {states[0].lower()}; array tasks: " + (
            ", ".join(f"{arrays.count(s)} {s.lower()}" for s in sorted(set(arrays))) if arrays else "none left")
        if line != last:
            print(f"sweep: {line}", flush=True)
            last = line
        time.sleep(poll_s)
    path = os.path.join(sweep.output, "summary", "gather.json")
    try:
        with open(path) as f:
            result = json.load(f)
        print(f"sweep: the gather job {gid} wrote {os.path.join(sweep.output, 'summary')}", flush=True)
        gather_mod.report(result)
        return result["exit_code"]
    except (OSError, ValueError, KeyError):
        prepare.stderr(f"sweep: the gather job {gid} ended without writing {path}; its log: "
                       f"{os.path.join(sweep.output, 'slurm', 'logs', f'gather-{gid}.out')}")
        return 4
