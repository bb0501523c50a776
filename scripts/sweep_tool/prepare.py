"""Before any run: every task's scene checked by chute-sim's own validator, and the task list
written into the sweep's folder (or compared with the one there)."""
import concurrent.futures
import contextlib
import hashlib
import json
import os
import re
import subprocess
import sys

import yaml

from . import spec

INPUTS = "inputs.json"
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class SweepStateError(Exception):
    """The sweep's folder disagrees with the sweep file (exit 4)."""


def chute_binary():
    """CHUTE_BIN, or this checkout's build/chute-sim."""
    b = os.environ.get("CHUTE_BIN") or os.path.join(REPO, "build", "chute-sim")
    return os.path.abspath(b)


def require_binary(binary):
    if not (os.path.isfile(binary) and os.access(binary, os.X_OK)):
        raise SweepStateError(f"no chute-sim at {binary}: build it with `bash scripts/build.sh`, or set CHUTE_BIN")


def scene_keys(binary):
    """Every scene key chute-sim knows (the first column of `chute-sim check --keys`), with its unit."""
    r = subprocess.run([binary, "check", "--keys"], capture_output=True, text=True)
    if r.returncode != 0:
        raise SweepStateError(f"`{binary} check --keys` failed (exit {r.returncode}): {r.stderr.strip()}")
    keys = {}
    for line in r.stdout.splitlines():
        cols = re.split(r"\s{2,}", line.strip())
        if len(cols) >= 3 and re.fullmatch(r"[a-z_][A-Za-z0-9_.]*", cols[0]):
            keys[cols[0]] = cols[2]
    return keys


def check_command(binary, sweep, task):
    cmd = [binary, "check", task.scene]
    for k, v in task.overrides:
        cmd += ["--set", f"{k}={v}"]
    return cmd


def _fingerprint(sweep, text, binary):
    h = hashlib.sha256(text.encode())
    for p in sorted({t.scene for t in sweep.tasks()}) + [binary]:
        with open(p, "rb") as f:
            h.update(hashlib.sha256(f.read()).digest())
    return h.hexdigest()


def check_tasks(sweep, tasks, binary, jobs):
    """Runs `chute-sim check` on every task's scene, `jobs` at a time; raises SweepError naming
    the sweep file's line of the key the simulator rejected, with the simulator's message. A task
    list checked before with the same scene and binary is not checked again."""
    text = sweep.task_list_text(tasks)
    stamp = os.path.join(sweep.output, ".checked")
    fp = _fingerprint(sweep, text, binary)
    try:
        if open(stamp).read().strip() == fp:
            return 0
    except OSError:
        pass

    def one(task):
        r = subprocess.run(check_command(binary, sweep, task), capture_output=True, text=True)
        return task, r

    failures = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for task, r in pool.map(one, tasks):
            if r.returncode != 0:
                failures.append((task, r))
    if failures:
        lines = []
        for task, r in failures[:10]:
            msg = (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
            m = re.search(r"--set ([^=\s]+)=", msg)
            key = m.group(1) if m else ""
            line = sweep.key_lines.get(key, 0)
            where = f"{sweep.path}:{line}: " if line else f"{sweep.path}: "
            lines.append(f"{where}task {task.index} ({task.name}): {msg}")
        more = f"\n... and {len(failures) - 10} more" if len(failures) > 10 else ""
        raise spec.SweepError(sweep.path, 0, "",
                              f"{len(failures)} of {len(tasks)} tasks have a scene chute-sim rejects "
                              f"(nothing was run):\n  " + "\n  ".join(lines) + more)
    os.makedirs(sweep.output, exist_ok=True)
    _atomic_write(stamp, fp + "\n")
    return len(tasks)


@contextlib.contextmanager
def replacing(path):
    """A temporary name beside `path` to write to; it takes the name only when the writing
    succeeded, and is removed when it failed (a full disk leaves the earlier file, never a part)."""
    stem, ext = os.path.splitext(os.path.basename(path))   # the extension kept: writers choose by it
    tmp = os.path.join(os.path.dirname(path), f".{stem}.tmp-{os.getpid()}{ext}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise


def _atomic_write(path, text):
    with replacing(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())


SWEEP_FOLDERS = ("runs", "logs", "records", "summary", "slurm")


def check_folders(sweep):
    """Raises SweepStateError when the sweep's output, or a folder the sweep writes in it, is
    there but is not a folder (before anything is run or written)."""
    for path in [sweep.output] + [os.path.join(sweep.output, sub) for sub in SWEEP_FOLDERS]:
        if os.path.lexists(path) and not os.path.isdir(path):
            raise SweepStateError(f"{path} is not a folder, and the sweep writes its files in it; move it aside "
                                  f"or choose another output folder (output: in the sweep file, or --out)")


def started(sweep):
    """True when any task of the sweep's folder has a record or a run file."""
    for sub in ("records", "runs"):
        d = os.path.join(sweep.output, sub)
        for _, _, files in os.walk(d):
            if files:
                return True
    return False


def compare_task_list(sweep, tasks):
    """None when the folder's task list is the expansion's, byte for byte; otherwise a message
    naming the first task that differs."""
    path = os.path.join(sweep.output, spec.TASK_LIST)
    try:
        old = open(path, encoding="utf-8").read()
    except FileNotFoundError:
        return "missing"
    new = sweep.task_list_text(tasks)
    if old == new:
        return None
    old_lines, new_lines = old.splitlines(), new.splitlines()
    for i, (a, b) in enumerate(zip(old_lines, new_lines)):
        if a != b:
            return f"line {i + 1} of {path} is\n    {a}\n  but the sweep file now gives\n    {b}"
    return (f"{path} has {len(old_lines) - 2} tasks but the sweep file now gives {len(new_lines) - 2}")


def _file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def task_input_files(task):
    """The files a task's scene is made from: its scene file and, with initial.kind file, the
    start file (from the task's overrides or the scene, relative to the scene's folder)."""
    files = [task.scene]
    try:
        with open(task.scene, encoding="utf-8") as f:
            scene = yaml.safe_load(f) or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return files   # chute-sim check has named what is wrong with it
    initial = scene.get("initial") if isinstance(scene, dict) else None
    initial = dict(initial) if isinstance(initial, dict) else {}
    for key, value in task.overrides:
        if key.startswith("initial."):
            initial[key[len("initial."):]] = value
    start = initial.get("file")
    if initial.get("kind") == "file" and isinstance(start, str) and start:
        files.append(os.path.normpath(os.path.join(os.path.dirname(task.scene), start)))
    return files


def input_digests(tasks):
    """{path: sha256 of its content} over every file the tasks' scenes are made from."""
    digests = {}
    for t in tasks:
        for path in task_input_files(t):
            if path not in digests:
                try:
                    digests[path] = _file_digest(path)
                except OSError as exc:
                    digests[path] = f"unreadable: {exc.strerror}"
    return digests


def _stored_digests(sweep):
    try:
        with open(os.path.join(sweep.output, INPUTS), encoding="utf-8") as f:
            return json.load(f)["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def changed_inputs(sweep, digests):
    """None when every file of `digests` (input_digests of some tasks) holds what it held when the
    task list was written (OUT/inputs.json), else a message naming the first file that changed."""
    stored = _stored_digests(sweep)
    if stored is None:
        return None
    for path, digest in digests.items():
        old = stored.get(path)
        if old is not None and old != digest:
            return (f"{path} changed since the sweep's task list was written (sha256 {old[:12]}... then, "
                    f"{digest[:12]}... now)")
        if old is None:
            return f"{path} is a new input, not among the sweep's inputs when its task list was written"
    return None


def refuse_changed_sweep(sweep, diff, digests):
    """For a folder whose tasks have started: raises SweepStateError when the sweep file gives
    another task list (`diff`) or a file the scenes are made from changed (`digests`)."""
    if diff is not None:
        raise SweepStateError(
            f"the sweep file {sweep.path} no longer gives the task list of {sweep.output}, whose tasks have "
            f"started: {diff}\nA task keeps its index and name only while the sweep file is unchanged; "
            f"use a new output folder (output: in the sweep file, or --out) for the changed sweep")
    changed = changed_inputs(sweep, digests)
    if changed:
        raise SweepStateError(
            f"a scene of the sweep {sweep.path} is no longer what its started tasks ran with: {changed}\n"
            f"The tasks of one sweep all run one set of inputs; restore the file, or use a new output folder "
            f"(output: in the sweep file, or --out) for the changed inputs")


def write_task_list(sweep, tasks, diff, digests):
    """Writes OUT/tasks.tsv (and OUT/sweep.yaml, the sweep file as expanded) when `diff` (from
    compare_task_list) says it differs, and OUT/inputs.json from `digests`; a folder whose tasks
    have started has been checked against both by refuse_changed_sweep."""
    os.makedirs(sweep.output, exist_ok=True)
    _atomic_write(os.path.join(sweep.output, INPUTS), json.dumps({"files": digests}, indent=1, sort_keys=True) + "\n")
    if diff is None:
        _atomic_write(os.path.join(sweep.output, "sweep.yaml"), sweep.text)
        return False
    _atomic_write(os.path.join(sweep.output, spec.TASK_LIST), sweep.task_list_text(tasks))
    _atomic_write(os.path.join(sweep.output, "sweep.yaml"), sweep.text)
    manifest = {"sweep_file": os.path.abspath(sweep.path), "scene": sweep.scene, "tasks": len(tasks),
                "combine": sweep.combine, "axes": [a.key for a in sweep.axes]}
    _atomic_write(os.path.join(sweep.output, "sweep.json"), json.dumps(manifest, indent=1) + "\n")
    return True


def prepare(path, output, jobs, quiet=False, check_sweep=None):
    """Load, validate and expand a sweep file; check every task's scene; write the task list.
    `check_sweep(sweep)`, when given, may refuse the loaded sweep before anything is written.
    Returns (sweep, tasks, binary, units of the scene keys)."""
    binary = chute_binary()
    require_binary(binary)
    keys = scene_keys(binary)
    sweep = spec.load(path, output, keys)
    if check_sweep is not None:
        check_sweep(sweep)
    check_folders(sweep)
    tasks = spec.expand(sweep)
    diff = compare_task_list(sweep, tasks)
    digests = input_digests(tasks)
    if diff != "missing" and started(sweep):
        refuse_changed_sweep(sweep, diff, digests)
    checked = check_tasks(sweep, tasks, binary, jobs)
    wrote = write_task_list(sweep, tasks, diff, digests)
    if not quiet:
        what = f"checked {checked} scenes with chute-sim check" if checked else "scenes checked before"
        print(f"sweep: {len(tasks)} tasks ({sweep.combine} of {', '.join(a.key for a in sweep.axes)}); {what}; "
              f"task list {'written to' if wrote else 'unchanged in'} {os.path.join(sweep.output, spec.TASK_LIST)}",
              flush=True)
    return sweep, tasks, binary, keys


def load_for_task(path, output):
    """The sweep and its tasks for one task or a gather: the folder's task list must be the
    sweep file's expansion (written by expand, run or submit)."""
    sweep = spec.load(path, output)
    check_folders(sweep)
    tasks = spec.expand(sweep)
    diff = compare_task_list(sweep, tasks)
    if diff == "missing":
        raise SweepStateError(f"no task list in {sweep.output}: run `scripts/sweep expand {path}` "
                              f"(or sweep run / sweep submit) first")
    if diff is not None:
        raise SweepStateError(f"the sweep file {path} no longer gives the task list of {sweep.output}: {diff}\n"
                              f"use a new output folder for the changed sweep")
    return sweep, tasks


def stderr(msg):
    print(msg, file=sys.stderr, flush=True)
