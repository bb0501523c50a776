"""One task of a sweep: the one command every runner calls (`scripts/sweep task FILE INDEX`).

Idempotent: a complete output (its run status says so and `chute-sim verify` finds no damage)
is skipped; an interrupted one (SIGTERM, SIGINT, SIGKILL, a crash, a full disk) is resumed with
`chute-sim run --resume`, or run again from the start when chute-sim says the file cannot be
resumed (exit 1: no checkpoint yet, a scene with observers); one that stopped with a numerical
failure is kept and run again only with --rerun-failed. A file chute-sim refuses for what it
holds or for the disk (exit 4: damage, no room, a foreign checkpoint) and a damaged complete file
are kept as they are and the task fails naming them: nothing is started over on top of them.

Each task keeps OUT/logs/NAME.log (chute-sim's output, every attempt appended) and
OUT/records/NAME.json (its attempts: action, command, start, end, wall time, host, exit code,
signal, Slurm job), written atomically; `sweep gather` reads them.

A SIGTERM or SIGINT is passed on to chute-sim, which checkpoints and exits 5. In a Slurm array
task started by `sweep submit`'s array script (SWEEP_REQUEUE_ON_TERM=1), a SIGTERM (from
--signal=B:TERM@N before the time limit, or scancel --signal=TERM) then requeues the array task
(scontrol requeue), so that its next attempt resumes. A task that Slurm itself is cancelling or
requeueing is not requeued again.
"""
import datetime
import fcntl
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import time

from . import prepare

sys.path.insert(0, os.path.join(prepare.REPO, "scripts", "analysis"))
import chute_data  # noqa: E402

DONE = ("completed", "steady_state")
# chute-sim's exit code when --resume finds a file it cannot continue and nothing in it is worth
# keeping (no checkpoint, observers whose state no checkpoint carries): the task starts over.
# Its exit 4 (an I/O refusal, damage) never leads to a fresh run over the file.
NOT_RESUMABLE = 1
DAMAGED = "damaged"
EXIT_REFUSED = 4   # a task not run because of what its files hold (damage, changed inputs)


def paths(sweep, task):
    out = sweep.output
    return {"h5": os.path.join(out, task.output),
            "log": os.path.join(out, "logs", task.name + ".log"),
            "record": os.path.join(out, "records", task.name + ".json"),
            "lock": os.path.join(out, "records", task.name + ".lock")}


_verified = {}   # (path, identity of the file) -> verify's finding, within one command


def _identity(st):
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def verify_finding(h5, binary=None):
    """None when `chute-sim verify` reads every row of the file back, else its finding (the
    damaged rows, or why it could not read the file)."""
    try:
        key = (h5, _identity(os.stat(h5)))
    except OSError as exc:
        return f"cannot read it ({exc.strerror})"
    if key not in _verified:
        r = subprocess.run([binary or prepare.chute_binary(), "verify", h5], capture_output=True, text=True,
                           stdin=subprocess.DEVNULL)
        lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
        damage = [ln for ln in lines if ln.startswith("damaged:")]
        _verified[key] = None if r.returncode == 0 else (
            (damage or lines or [f"chute-sim verify exited {r.returncode}"])[-1])
    return _verified[key]


def file_status(h5, binary=None):
    """The state of a task's output: missing, unreadable, damaged (its status says it finished but
    `chute-sim verify` finds damage), or /parameters/run_status."""
    if not os.path.lexists(h5):
        return "missing"
    try:
        status = chute_data.run_status(h5)
    except Exception:  # noqa: BLE001 (any h5py or OS error)
        return "unreadable"
    if status in DONE and verify_finding(h5, binary) is not None:
        return DAMAGED
    return status


def read_record(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def write_record(path, record):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    prepare._atomic_write(path, json.dumps(record, indent=1) + "\n")


def now_iso():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def slurm_job():
    e = os.environ
    if "SLURM_ARRAY_JOB_ID" in e and "SLURM_ARRAY_TASK_ID" in e:
        return f"{e['SLURM_ARRAY_JOB_ID']}_{e['SLURM_ARRAY_TASK_ID']}"
    return e.get("SLURM_JOB_ID")


class Signals:
    """SIGTERM and SIGINT, passed on to the running child and remembered."""

    def __init__(self):
        self.child = None
        self.received = []
        for s in (signal.SIGTERM, signal.SIGINT):
            signal.signal(s, self._handle)

    def _handle(self, signum, _frame):
        self.received.append(signum)
        if self.child is not None and self.child.poll() is None:
            try:
                self.child.send_signal(signum)
            except OSError:
                pass


def _requeue_under_slurm(log):
    """Requeues this array task after a SIGTERM stopped it, unless Slurm is already ending it
    (a cancel or its own requeue puts it in COMPLETING; a signal alone leaves it RUNNING)."""
    job = slurm_job()
    if not job:
        return "not under Slurm"
    r = subprocess.run(["scontrol", "show", "job", "-o", job], capture_output=True, text=True)
    state = next((w.split("=", 1)[1] for w in r.stdout.split() if w.startswith("JobState=")), "unknown")
    if state != "RUNNING":
        return f"not requeued by the task: Slurm has it in state {state} (a cancel, or its own requeue)"
    r = subprocess.run(["scontrol", "requeue", job], capture_output=True, text=True)
    if r.returncode != 0:
        return f"scontrol requeue {job} failed (exit {r.returncode}): {r.stderr.strip()}"
    return f"requeued {job}: its next attempt resumes"


def task_record(sweep, task):
    """The task's record as stored, or a new one."""
    p = paths(sweep, task)
    return read_record(p["record"]) or {"index": task.index, "name": task.name, "output": task.output,
                                        "log": os.path.relpath(p["log"], sweep.output), "attempts": []}


def refuse(sweep, task, status, message):
    """A task that is not run, for what its files hold: said on stderr and in its record
    (`refused`, which gather reports); returns exit 4."""
    p = paths(sweep, task)
    print(f"sweep task {task.index} ({task.name}): {message}", file=sys.stderr, flush=True)
    record = task_record(sweep, task)
    record.update(exit_code=EXIT_REFUSED, status=status, refused=message, refused_at=now_iso())
    write_record(p["record"], record)
    return EXIT_REFUSED


def run_task(sweep, task, binary, rerun_failed=False, quiet=False):
    """Runs one task to its end; returns its exit code (0 when its output is complete)."""
    p = paths(sweep, task)
    for d in ("h5", "log", "record"):
        os.makedirs(os.path.dirname(p[d]), exist_ok=True)
    deadline = os.environ.get("CHUTE_BATCH_DEADLINE")
    if os.path.exists(os.path.join(sweep.output, "STOP")) or (deadline and time.time() >= float(deadline)):
        print(f"sweep task {task.index} ({task.name}): not started (stop file {sweep.output}/STOP or deadline "
              f"CHUTE_BATCH_DEADLINE)", flush=True)
        return 0
    lock = open(p["lock"], "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        print(f"sweep task {task.index} ({task.name}): another process runs this task now; not started",
              file=sys.stderr, flush=True)
        return 75
    lock.write(f"{socket.gethostname()} {os.getpid()}\n")
    lock.flush()

    record = task_record(sweep, task)
    status = file_status(p["h5"], binary)
    say = (lambda m: None) if quiet else (lambda m: print(f"sweep task {task.index} ({task.name}): {m}", flush=True))
    if status in DONE:
        say(f"complete ({status}), skipped")
        return 0
    if status in (DAMAGED, "unreadable"):
        finding = verify_finding(p["h5"], binary) if status == DAMAGED else "it cannot be read as HDF5"
        return refuse(sweep, task, status, f"its run file {p['h5']} is {status} ({finding}); kept as it is: "
                                           f"move it aside to run the task anew")
    changed = prepare.changed_inputs(sweep, prepare.input_digests([task]))
    if changed:
        return refuse(sweep, task, status, f"not run: {changed}; restore it, or use a new output folder for the "
                                           f"changed inputs")
    if status == "numerical_failure" and not rerun_failed:
        code = record.get("exit_code", 3) or 3
        say(f"stopped with a numerical failure (exit {code}); kept (--rerun-failed runs it again); log {p['log']}")
        return code

    fresh = [binary, "run", task.scene] + [a for k, v in task.overrides for a in ("--set", f"{k}={v}")] + \
            ["-o", p["h5"]]
    signals = Signals()
    if status == "missing":
        plan = [("fresh", fresh)]
    elif status == "numerical_failure":
        plan = [("rerun", fresh + ["--overwrite"])]
    else:   # interrupted, running (killed), io_failure, unknown
        plan = [("resume", [binary, "run", "--resume", p["h5"]]), ("fresh", fresh + ["--overwrite"])]

    record.pop("refused", None)
    record.pop("refused_at", None)
    code = 0
    for i, (action, cmd) in enumerate(plan):
        if signals.received:
            break
        code, attempt = _attempt(record, p, action, cmd, signals)
        if action == "resume" and code == NOT_RESUMABLE and not signals.received:
            attempt["note"] = "chute-sim cannot resume this file (see the log); the task runs again from the start"
            write_record(p["record"], record)
            continue
        break
    if code == 0:
        st = file_status(p["h5"], binary)
        if st not in DONE:
            code = 70
            record["attempts"][-1]["note"] = f"chute-sim exited 0 but the file's status is {st}"
    if signals.received and code == 5 and os.environ.get("SWEEP_REQUEUE_ON_TERM") == "1":   # set by array.sbatch
        record["attempts"][-1]["requeue"] = _requeue_under_slurm(p["log"])
    record["exit_code"] = code
    record["status"] = file_status(p["h5"], binary)
    write_record(p["record"], record)
    say(f"{record['attempts'][-1]['action'] if record['attempts'] else 'nothing run'}: exit {code}, "
        f"status {record['status']}" + (f"; {record['attempts'][-1].get('requeue')}" if record['attempts'] and
                                         record['attempts'][-1].get('requeue') else "") + f"; log {p['log']}")
    return code


def _attempt(record, p, action, cmd, signals):
    attempt = {"action": action, "command": shlex.join(cmd), "start": now_iso(), "end": None,
               "host": socket.gethostname(), "pid": os.getpid(), "exit_code": None}
    job = slurm_job()
    if job:
        attempt["slurm_job"] = job
        attempt["slurm_restart_count"] = int(os.environ.get("SLURM_RESTART_COUNT", "0") or 0)
    record["attempts"].append(attempt)
    write_record(p["record"], record)
    t0 = time.monotonic()
    with open(p["log"], "a", encoding="utf-8") as log:
        log.write(f"=== {attempt['start']} {attempt['host']} {action}: {attempt['command']}\n")
        log.flush()
        child = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        signals.child = child
        if signals.received:   # a signal before the child could get it
            child.send_signal(signals.received[-1])
        code = child.wait()
        signals.child = None
        if code < 0:   # killed by a signal: the shell's convention
            attempt["signal"] = signal.Signals(-code).name
            code = 128 - code
        log.write(f"=== exit {code} after {time.monotonic() - t0:.3f} s\n")
    attempt.update(end=now_iso(), wall_s=round(time.monotonic() - t0, 3), exit_code=code)
    if signals.received:
        attempt["signals_received"] = [signal.Signals(s).name for s in signals.received]
    write_record(p["record"], record)
    return code, attempt
