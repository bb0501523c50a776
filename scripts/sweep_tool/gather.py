"""Gather: one summary row per task of a sweep, failures included.

OUT/summary/summary.csv      one row per task (floats written exactly: Python's repr, nan)
OUT/summary/summary.units.csv  the same header and one row of units
OUT/summary/summary.h5       /summary/<column>, one dataset per column with attributes units and
                             description; the root's attributes hold the sweep file's text
OUT/summary/velocity_vs_angle.png   when an axis is chute.angle_deg
OUT/summary/gather.json      counts, the failed tasks and the exit code
"""
import csv
import json
import math
import os
import sys

import numpy as np

from . import prepare, task as task_mod

sys.path.insert(0, os.path.join(prepare.REPO, "scripts", "analysis"))
sys.path.insert(0, os.path.join(prepare.REPO, "scripts", "tools"))
import chute_data  # noqa: E402

TASK_COLUMNS = [
    ("index", "-", "the task's index in the task list (tasks.tsv)"),
    ("name", "-", "the task's name; its run is runs/NAME.h5"),
]
STATE_COLUMNS = [
    ("failed", "-", "true unless the run finished (completed or steady_state) and its last attempt exited 0"),
    ("status", "-", "/parameters/run_status of the run file; not_run (no file), unreadable, or damaged "
                    "(chute-sim verify finds damaged rows: no observable is read from it)"),
    ("exit_code", "-", "chute-sim's exit code in the task's last attempt (-1: never run by the sweep)"),
    ("message", "-", "why the run stopped, when it did not finish: the file's run_status message or the log's error line"),
    ("last_step", "steps", "the last step the file holds (/parameters/run_status last_step; -1 without a file)"),
    ("wall_s", "s", "wall time of the run's attempts since it was last started from step 0 (resumes added)"),
    ("attempts", "-", "attempts since the run was last started from step 0"),
    ("host", "-", "the host of the last attempt"),
    ("slurm_job", "-", "the Slurm array task of the last attempt (empty when run locally)"),
    ("output", "-", "the run file, relative to the sweep folder"),
    ("log", "-", "the task's log, relative to the sweep folder"),
]
OBS_DESCRIPTIONS = {
    "N": "flowing discs", "dt": "time step", "end_time_s": "time of the last energy sample",
    "mean_vx": "mean v_x over all discs and the trajectory frames of the last velocity_window of the run (negative: downhill)",
    "T_end": "translational kinetic energy at the last energy sample",
    "steady_reached": "steady state detected", "steady_time_s": "time of the steady state (NaN: none)",
    "kink_detected": "kink detected", "kink_step": "step of the kink (-1: none)", "kink_time_s": "time of the kink (NaN: none)",
    "h95_m": "height below which 95 % of the disc centres lie, last frame", "h50_m": "median disc-centre height, last frame",
    "max_energy_residual": "largest |E(t) - E(0)| / E_play(t) over the energy samples (chute_data.max_energy_residual)",
}
PHYSICS_INTS = {"N", "kink_step"}
PHYSICS_BOOLS = {"steady_reached", "kink_detected"}


def _fmt(v):
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def _axis_value(text):
    """An axis value as a number when it is one, else the text."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _log_error(log):
    """The last `chute-sim: ...` line of a log (the simulator's error message)."""
    try:
        with open(log, encoding="utf-8", errors="replace") as f:
            lines = [ln.strip() for ln in f if ln.startswith("chute-sim: ")]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def _since_start(record):
    """The attempts since the run was last started from step 0."""
    attempts = (record or {}).get("attempts", [])
    first = 0
    for i, a in enumerate(attempts):
        if a.get("action") in ("fresh", "rerun"):
            first = i
    return attempts[first:]


def task_row(sweep, task, energy_times, window):
    p = task_mod.paths(sweep, task)
    record = task_mod.read_record(p["record"])
    status = task_mod.file_status(p["h5"])
    if status == "missing":
        status = "not_run"
    attempts = _since_start(record)
    last = attempts[-1] if attempts else {}
    exit_code = last.get("exit_code")
    if exit_code is None:
        exit_code = -1
    row = {"index": task.index, "name": task.name}
    for a, v in zip(sweep.axes, _picks(sweep, task)):
        row[a.key] = v
    failed = status not in task_mod.DONE or (exit_code not in (0, -1))
    message = ""
    run, unreadable = None, ""
    if status not in ("not_run", "unreadable", task_mod.DAMAGED):
        try:
            run = chute_data.Run(p["h5"])
        except Exception as exc:  # noqa: BLE001 (any h5py or OS error: the row says it, the sweep goes on)
            failed, unreadable = True, f"the run file cannot be read: {exc}"
    if failed:
        parts = []
        if status == task_mod.DAMAGED:
            parts.append(f"damaged ({task_mod.verify_finding(p['h5'])}); no observable is read from it")
        if unreadable:
            parts.append(unreadable)
        if (record or {}).get("refused"):
            parts.append(record["refused"])
        if run is not None and run.message:
            parts.append(run.message)
        err = _log_error(p["log"])
        if err and not any(err.endswith(m) or m in err for m in parts):
            parts.append(err)
        if not parts:
            parts.append({"not_run": "not run (no output file)", "unreadable": "the output file cannot be read"}
                         .get(status, f"run status {status}") if exit_code == -1 or status != "not_run"
                         else f"exit {exit_code}, no output file")
        if last and last.get("end") is None:
            parts.append("its last attempt never finished (the task itself was killed)")
        message = "; ".join(parts)
    wall = sum(a.get("wall_s") or 0.0 for a in attempts) if attempts else math.nan
    row.update(failed=failed, status=status, exit_code=int(exit_code), message=message,
               last_step=int(run.last_step) if run is not None else -1, wall_s=float(wall),
               attempts=len(attempts), host=last.get("host", ""), slurm_job=last.get("slurm_job", ""),
               output=task.output, log=os.path.relpath(p["log"], sweep.output))
    units = chute_data.observable_units(energy_times)
    observed = None
    if run is not None:
        try:
            observed = chute_data.observables(run, energy_times, window)
        except Exception as exc:  # noqa: BLE001 (rows h5py cannot read)
            row.update(failed=True, message="; ".join(m for m in (row["message"], f"its observables cannot be read: "
                                                                                  f"{exc}") if m))
    if observed is not None:
        row.update(observed)
    else:
        row.update({c: (-1 if c in PHYSICS_INTS else False if c in PHYSICS_BOOLS else math.nan) for c in units})
        row["N"] = 0
    return row


def _picks(sweep, task):
    """The axis values of a task: numbers where they are numbers, variant labels as text."""
    return [_axis_value(v) if a.variants is None else v for a, v in zip(sweep.axes, task.picks)]


def columns(sweep, keys_units, energy_times):
    cols = list(TASK_COLUMNS)
    for a in sweep.axes:
        unit = keys_units.get(a.key, "-") if a.variants is None else "-"
        cols.append((a.key, unit, f"axis: {'the scene key ' + a.key if a.variants is None else 'the variant of ' + a.key}"))
    cols += STATE_COLUMNS
    for c, u in chute_data.observable_units(energy_times).items():
        desc = OBS_DESCRIPTIONS.get(c) or f"translational kinetic energy at {c[2:-1]} s (NaN: not reached)"
        cols.append((c, u, desc))
    return cols


def gather(sweep, tasks, keys_units=None, quiet=False):
    """Writes the summary; returns (exit code, gather.json dict)."""
    energy_times = [float(t) for t in sweep.summary["energy_times_s"]]
    window = float(sweep.summary["velocity_window"])
    out = os.path.join(sweep.output, "summary")
    os.makedirs(out, exist_ok=True)
    try:   # written last: a gather that stops part way leaves none, never an earlier one's exit 0
        os.remove(os.path.join(out, "gather.json"))
    except FileNotFoundError:
        pass
    rows = [task_row(sweep, t, energy_times, window) for t in tasks]
    cols = columns(sweep, keys_units or {}, energy_times)
    names = [c for c, _, _ in cols]
    _write_csv(os.path.join(out, "summary.csv"), names, [[_fmt(r[c]) for c in names] for r in rows])
    _write_csv(os.path.join(out, "summary.units.csv"), names, [[u for _, u, _ in cols]])
    _write_h5(os.path.join(out, "summary.h5"), sweep, cols, rows)
    angle = next((a for a in sweep.axes if a.key == "chute.angle_deg"), None)
    if angle is not None:
        with prepare.replacing(os.path.join(out, "velocity_vs_angle.png")) as tmp:
            _plot(sweep, rows, angle, tmp)
    failed = [r for r in rows if r["failed"]]
    result = {"tasks": len(rows), "failed": len(failed), "exit_code": 3 if failed else 0,
              "failed_tasks": [{"index": r["index"], "name": r["name"], "status": r["status"],
                                "exit_code": r["exit_code"], "message": r["message"],
                                "log": os.path.join(sweep.output, r["log"])} for r in failed]}
    prepare._atomic_write(os.path.join(out, "gather.json"), json.dumps(result, indent=1) + "\n")
    if not quiet:
        print(f"sweep: summary of {len(rows)} tasks in {out}/summary.csv (units: summary.units.csv), summary.h5"
              + (", velocity_vs_angle.png" if angle is not None else ""))
    report(result, quiet)
    return result["exit_code"], result


def report(result, quiet=False):
    """'N of M tasks failed; logs: ...' and a line per failed task (stderr), from gather.json."""
    failed = result["failed_tasks"]
    if failed:
        shown = failed[:20]
        logs = " ".join(r["log"] for r in shown) + (" ..." if len(failed) > 20 else "")
        print(f"sweep: {len(failed)} of {result['tasks']} tasks failed; logs: {logs}", file=sys.stderr)
        for r in shown:
            print(f"  task {r['index']} ({r['name']}): {r['status']}, exit {r['exit_code']}: {r['message']}",
                  file=sys.stderr)
    elif not quiet:
        print(f"sweep: all {result['tasks']} tasks complete")


def _write_csv(path, header, rows):
    with prepare.replacing(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def _write_h5(path, sweep, cols, rows):
    import h5py
    with prepare.replacing(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["sweep_file"] = os.path.abspath(sweep.path)
        f.attrs["sweep_yaml"] = sweep.text
        f.attrs["scene"] = sweep.scene
        f.attrs["description"] = ("one row per task of a chute-sim sweep (scripts/sweep gather); "
                                  "docs/guide/sweeps.md names every column")
        g = f.create_group("summary")
        for c, unit, desc in cols:
            vals = [r[c] for r in rows]
            if all(isinstance(v, (bool, np.bool_)) for v in vals):
                data = np.array(vals, dtype=bool)
            elif all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in vals):
                data = np.array(vals, dtype=np.int64)
            elif all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in vals):
                data = np.array(vals, dtype=np.float64)
            else:
                data = np.array([str(v) for v in vals], dtype=h5py.string_dtype())
            d = g.create_dataset(c, data=data)
            d.attrs["units"] = unit
            d.attrs["description"] = desc


def _plot(sweep, rows, angle_axis, path):
    import summarize
    others = [a for a in sweep.axes if a is not angle_axis and a.key != "seed"]
    points = []
    for r in rows:
        group = ", ".join(f"{a.key}={r[a.key]}" for a in others)
        points.append({"group": group, "angle_deg": float(r[angle_axis.key]), "mean_vx": r["mean_vx"],
                       "end_time_s": r["end_time_s"], "ok": not r["failed"]})
    summarize.plot_velocity_vs_angle(points, path, window=float(sweep.summary["velocity_window"]))
