"""scripts/sweep: the command line."""
import argparse
import os
import sys

from . import gather as gather_mod
from . import prepare, runners, spec
from . import task as task_mod

CORES = len(os.sched_getaffinity(0))

EXIT_CODES = """exit codes:
  0  every task complete (expand, submit without --wait: the task list is written and submitted)
  1  usage: a malformed command line (e.g. --jobs 0)
  2  bad sweep file, or a task's scene chute-sim rejects: nothing was run
  3  one or more tasks failed, did not run or have a damaged file (the summary has their status,
     exit code and message; status lists them)
  4  the sweep's folder disagrees with the sweep file (a changed task list, a scene or start file
     changed since tasks started), a task's file is damaged or chute-sim refused to resume it
     (task), an I/O error (a full disk, a path that is a file), or Slurm refused
  5  task: chute-sim was interrupted (SIGINT/SIGTERM); the next `sweep task` or `sweep run` resumes it
"""

DESCRIPTION = """Run a chute-sim sweep: a sweep file (docs/guide/sweeps.md) names a base scene, the axes and
an output folder; every runner calls the same `sweep task FILE INDEX`.

  scripts/sweep expand FILE            validate, write OUT/tasks.tsv and print it
  scripts/sweep run FILE [--jobs N]    run the tasks on this machine (GNU parallel or xargs), gather
  scripts/sweep submit FILE [--wait]   a Slurm job array and a gather job after it
  scripts/sweep task FILE INDEX        run one task (what the runners call)
  scripts/sweep gather FILE            the summary (CSV, HDF5, plot); exit 3 when a task failed
  scripts/sweep status FILE            how many tasks are complete, failed, interrupted, not run
"""


def _jobs(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer; valid: an integer >= 1 "
                                         f"(runs at a time; default: {CORES}, the cores here)") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n} is not valid; valid: an integer >= 1 "
                                         f"(runs at a time; default: {CORES}, the cores here)")
    return n


def _positive_int(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer >= 1") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n} is not an integer >= 1")
    return n


class _Parser(argparse.ArgumentParser):
    """argparse, with exit 1 for a malformed command line (argparse's own is 2, the code of a
    bad sweep file here)."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(1, f"{self.prog}: error: {message}\n")


def parser():
    ap = _Parser(prog="scripts/sweep", description=DESCRIPTION, epilog=EXIT_CODES,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    def add(name, help_):
        p = sub.add_parser(name, help=help_, description=help_, epilog=EXIT_CODES,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("file", metavar="SWEEP.yaml", help="the sweep file")
        p.add_argument("--out", metavar="DIR", help="output folder (default: the sweep file's output:)")
        return p

    p = add("expand", "Validate the sweep file and every task's scene, write OUT/tasks.tsv, print it")
    p.add_argument("--jobs", type=_jobs, default=CORES, help="scene checks at a time (default: the cores)")
    p.add_argument("-q", "--quiet", action="store_true", help="do not print the task list")

    p = add("run", "Run every task that is not complete on this machine, then gather")
    p.add_argument("--jobs", type=_jobs, default=CORES,
                   help=f"runs at a time, an integer >= 1 (default: {CORES}, the cores here)")
    p.add_argument("--rerun-failed", action="store_true", help="run tasks that stopped with a numerical failure again")
    p.add_argument("--launcher", choices=("auto", "parallel", "xargs"), default="auto",
                   help="GNU parallel (auto: when installed) or xargs -P")

    p = add("submit", "Submit the tasks that are not complete as a Slurm job array, and a gather job after it")
    p.add_argument("--time", help="time limit of one task (sbatch --time; default: slurm.time or 01:00:00)")
    p.add_argument("--mem", help="memory of one task (sbatch --mem; default: slurm.mem or 1G)")
    p.add_argument("--max-parallel", type=_positive_int, help="array tasks at a time (%%M; default: slurm.max_parallel or 100)")
    p.add_argument("--partition", help="partition (default: slurm.partition or the cluster's default)")
    p.add_argument("--rerun-failed", action="store_true", help="run tasks that stopped with a numerical failure again")
    p.add_argument("--wait", action="store_true", help="wait for the gather job; exit with its code")
    p.add_argument("--dry-run", action="store_true", help="write the sbatch scripts and print the sbatch commands only")

    p = add("task", "Run one task (skip it when complete, resume it when interrupted)")
    p.add_argument("index", type=int, metavar="INDEX", help="the task's index in OUT/tasks.tsv")
    p.add_argument("--rerun-failed", action="store_true", help="run it again when it stopped with a numerical failure")

    add("gather", "Write the summary: OUT/summary/summary.csv, summary.units.csv, summary.h5, velocity_vs_angle.png")
    add("status", "Count the tasks by state; list the failed ones with their logs")
    return ap


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        return _dispatch(args)
    except spec.SweepError as exc:
        prepare.stderr(f"sweep: bad sweep file: {exc}")
        return 2
    except prepare.SweepStateError as exc:
        prepare.stderr(f"sweep: {exc}")
        return 4
    except OSError as exc:   # a full disk, a folder that is a file, a file that cannot be read
        where = f"{exc.filename}: " if exc.filename else ""
        prepare.stderr(f"sweep: {where}{exc.strerror or exc}; nothing more was written "
                       f"(exit 4: make room or fix the path, then run the same command again)")
        return 4


def _dispatch(a):
    if a.command == "expand":
        sweep, tasks, _, _ = prepare.prepare(a.file, a.out, a.jobs, quiet=a.quiet)
        if not a.quiet:
            sys.stdout.write(sweep.task_list_text(tasks))
        return 0
    if a.command == "run":
        sweep, tasks, _, keys = prepare.prepare(a.file, a.out, a.jobs)
        runners.run_local(sweep, tasks, a.jobs, a.rerun_failed, a.launcher)
        code, _ = gather_mod.gather(sweep, tasks, keys)
        return code
    if a.command == "submit":
        sweep, tasks, _, _ = prepare.prepare(a.file, a.out, CORES, check_sweep=runners.check_submittable)
        options = dict(sweep.slurm)
        for k in ("time", "mem", "max_parallel", "partition"):
            v = getattr(a, k)
            if v is not None:
                problem = spec.slurm_value_problem(k, v) if isinstance(v, str) else None
                if problem:
                    prepare.stderr(f"scripts/sweep submit: --{k.replace('_', '-')}: {problem!s}")
                    return 1
                options[k] = v
        sub = runners.submit(sweep, tasks, options, a.rerun_failed, a.dry_run)
        if a.wait and not a.dry_run:
            return runners.wait(sweep, sub)
        return 0
    if a.command == "task":
        sweep, tasks = prepare.load_for_task(a.file, a.out)
        if not 0 <= a.index < len(tasks):
            prepare.stderr(f"sweep task: index {a.index} is not valid; valid: 0 to {len(tasks) - 1} "
                           f"({len(tasks)} tasks in {os.path.join(sweep.output, spec.TASK_LIST)})")
            return 1
        binary = prepare.chute_binary()
        prepare.require_binary(binary)
        return task_mod.run_task(sweep, tasks[a.index], binary, a.rerun_failed)
    if a.command == "gather":
        sweep, tasks = prepare.load_for_task(a.file, a.out)
        keys = {}
        try:
            keys = prepare.scene_keys(prepare.chute_binary())
        except (OSError, prepare.SweepStateError):
            pass   # units of the axis columns only
        code, _ = gather_mod.gather(sweep, tasks, keys)
        return code
    if a.command == "status":
        sweep, tasks = prepare.load_for_task(a.file, a.out)
        return _status(sweep, tasks)
    raise AssertionError(a.command)


def _status(sweep, tasks):
    counts, failed, damaged = {}, [], []
    for t in tasks:
        p = task_mod.paths(sweep, t)
        st = task_mod.file_status(p["h5"])
        rec = task_mod.read_record(p["record"]) or {}
        state = ("complete" if st in task_mod.DONE else "not run" if st == "missing" else
                 "damaged" if st in (task_mod.DAMAGED, "unreadable") else
                 "failed" if st == "numerical_failure" or rec.get("refused") else "interrupted")
        if st == "missing" and rec.get("attempts"):
            state = "failed"
        counts[state] = counts.get(state, 0) + 1
        if state == "failed":
            failed.append((t, rec.get("exit_code"), p["log"]))
        if state == "damaged":
            finding = task_mod.verify_finding(p["h5"]) if st == task_mod.DAMAGED else "not readable as HDF5"
            damaged.append((t, p["h5"], finding))
    order = ("complete", "interrupted", "failed", "damaged", "not run")
    print(f"sweep {sweep.output}: {len(tasks)} tasks: " + ", ".join(f"{counts[k]} {k}" for k in order if k in counts))
    for t, code, log in failed[:50]:
        print(f"  failed: task {t.index} ({t.name}), exit {code}, log {log}")
    for t, h5, finding in damaged[:50]:
        print(f"  damaged: task {t.index} ({t.name}), {h5}: {finding}")
    return 0 if counts.get("complete", 0) == len(tasks) else 3
