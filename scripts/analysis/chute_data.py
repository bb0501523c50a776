"""Readers for chute-sim HDF5 outputs, shared by every analysis script: scripts/analysis/
(paper_figures.py, paper_claims.py, work_precision.py, overlap_stats.py), scripts/tools/
(summarize.py, run_summary.py, which put scripts/analysis on sys.path) and the batch scripts'
status checks (scripts/experiments/*.sh, through the command line below).

Needs h5py and numpy (use /usr/bin/python3). Every reader tolerates missing groups (a run that
stopped early, or a scene with an observable turned off) and returns None / NaN for them.

The energy-balance residual is defined once, here: energy_residual() / max_energy_residual().

Command line (for shell scripts):
  /usr/bin/python3 scripts/analysis/chute_data.py status FILE.h5   prints the run_status
      (completed, steady_state, numerical_failure, interrupted, ...); exit 1 if unreadable.
"""
import glob
import os
import re
import sys

import h5py
import numpy as np


def _s(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.shape == ():
        return _s(v[()])
    if isinstance(v, np.generic):
        return v.item()
    return v


class Run:
    """One chute-sim output file, read eagerly except the trajectory (read per frame)."""

    def __init__(self, path):
        self.path = path
        m = re.search(r"seed(\d+)\.h5$", os.path.basename(path))
        self.seed_from_name = int(m.group(1)) if m else None
        with h5py.File(path, "r") as f:
            p = f["/parameters"]
            self.params = {k: _s(v) for k, v in p.attrs.items()}
            rs = f.get("/parameters/run_status")
            self.status = _s(rs.attrs.get("status", "unknown")) if rs is not None else "unknown"
            self.last_step = _s(rs.attrs.get("last_step", -1)) if rs is not None else -1
            self.message = _s(rs.attrs.get("message", "")) if rs is not None else ""
            self.scene_yaml = _s(p["scene_resolved_yaml"][()]) if "scene_resolved_yaml" in p else ""
            self.dt = float(self.params.get("dt_s", np.nan))
            self.L = float(self.params.get("chute_length_m", np.nan))
            self.angle = float(self.params.get("angle_deg", np.nan))
            self.energy = {}
            if "/observables/energy" in f:
                for k, g in f["/observables/energy"].items():
                    self.energy[k] = (g["time"][()], g["value"][()])
            self.regime = {}
            if "/observables/regime" in f:
                self.regime = {k: _s(v) for k, v in f["/observables/regime"].attrs.items()}
            self.profiles = None
            if "/observables/profiles" in f:
                g = f["/observables/profiles"]
                self.profiles = {k: g[k][()] for k in g.keys()}
            self.clusters = None
            if "/observables/clusters" in f:
                g = f["/observables/clusters"]
                self.clusters = {k: g[k][()] for k in g.keys()}
                self.clusters.update({"attr_" + k: _s(v) for k, v in g.attrs.items()})
            fl = f.get("/particles/flow")
            self.radius = fl["radius"][()] if fl is not None and "radius" in fl else None
            self.N = int(len(self.radius)) if self.radius is not None else 0
            # the periodic length as the simulator wraps it (box/edges[0]; chute_length_m otherwise)
            self.box_length = (float(fl["box/edges"][0]) if fl is not None and "box/edges" in fl
                               else self.L)
            if fl is not None and "position" in fl:
                self.traj_step = fl["position/step"][()]
                self.traj_time = fl["position/time"][()]
            else:
                self.traj_step = np.zeros(0, dtype=np.int64)
                self.traj_time = np.zeros(0)
            bd = f.get("/particles/bed")
            if bd is not None and "position" in bd:
                self.bed_pos = bd["position"][()]
                self.bed_radius = bd["radius"][()]
            else:
                self.bed_pos = np.zeros((0, 2))
                self.bed_radius = np.zeros(0)
        self.seed = self.seed_from_name
        if self.seed is None:
            m = re.search(r"^seed:\s*(\d+)", self.scene_yaml, re.M)
            self.seed = int(m.group(1)) if m else None

    # ---- scene values from the resolved YAML (flat "key: value" lines under sections)
    def scene(self, dotted, default=None):
        sec, _, key = dotted.rpartition(".")
        cur = None
        for line in self.scene_yaml.splitlines():
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            if not line.startswith(" "):
                name = line.split(":")[0].strip()
                cur = name
                if sec == "" and name == key:
                    return line.split(":", 1)[1].split("#")[0].strip()
                continue
            if cur == sec:
                k, _, v = line.strip().partition(":")
                if k.strip() == key:
                    return v.split("#")[0].strip().strip('"')
        return default

    @property
    def ok(self):
        return self.status in ("completed", "steady_state")

    @property
    def end_time(self):
        t, _ = self.energy.get("kinetic_translational", (np.zeros(0), None))
        if len(t):
            return float(t[-1])
        return float(self.traj_time[-1]) if len(self.traj_time) else np.nan

    def E(self, name):
        return self.energy.get(name, (np.zeros(0), np.zeros(0)))

    def energy_at(self, name, t):
        tt, v = self.E(name)
        if len(tt) == 0 or t > tt[-1] + 1e-9 or t < tt[0] - 1e-9:
            return np.nan
        return float(np.interp(t, tt, v))

    @property
    def kink_detected(self):
        # The paper's kink joins two rising parts. The simulator's detector requires that; files
        # written before it did also flag a decay turning into a rise, which is not counted here.
        if not bool(self.regime.get("kink_detected", False)):
            return False
        a = float(self.regime.get("slope_before_J_per_s", np.nan))
        b = float(self.regime.get("slope_after_J_per_s", np.nan))
        return bool(a > 0 and b >= float(self.regime.get("kink_min_slope_ratio", 1.0)) * a)

    @property
    def kink_time(self):
        """Detected kink time (s), NaN when no kink was detected."""
        return float(self.regime.get("kink_time_s", np.nan)) if self.kink_detected else np.nan

    # ---- trajectory
    def frame_index(self, t):
        if len(self.traj_time) == 0:
            return None
        return int(np.argmin(np.abs(self.traj_time - t)))

    def frame(self, i):
        """(time, position (N,2), velocity (N,2), cluster_id (N,) or None) of trajectory frame i."""
        with h5py.File(self.path, "r") as f:
            pos = f["/particles/flow/position/value"][i]
            vel = f["/particles/flow/velocity/value"][i] if "/particles/flow/velocity" in f else None
        cid = None
        if self.clusters is not None and len(self.clusters.get("step", [])):
            j = np.nonzero(self.clusters["step"] == self.traj_step[i])[0]
            if len(j):
                cid = self.clusters["cluster_id"][j[0]]
        return float(self.traj_time[i]), pos, vel, cid

    def frames_between(self, t_from=-np.inf, t_to=np.inf):
        """Indices of the trajectory frames with t_from <= time <= t_to."""
        return np.nonzero((self.traj_time >= t_from) & (self.traj_time <= t_to))[0]

    def trajectory(self, name="position", frames=None):
        """/particles/flow/<name>/value (position, velocity: (frames, N, 2); angular_velocity:
        (frames, N)) of the trajectory frames `frames`: None (all), an int (one frame, without
        the frame axis) or indices in increasing order, as from frames_between. Empty when the
        file has no such frames."""
        with h5py.File(self.path, "r") as f:
            key = f"/particles/flow/{name}/value"
            if key not in f:
                return np.zeros((0, self.N, 2) if name != "angular_velocity" else (0, self.N))
            d = f[key]
            if frames is None:
                return d[()]
            if np.isscalar(frames):
                return d[int(frames)]
            idx = np.asarray(frames, dtype=np.int64)
            if len(idx) == 0:
                return np.zeros((0,) + d.shape[1:], dtype=d.dtype)
            # one contiguous read, then the selection (h5py's fancy indexing is slow)
            return d[idx[0]:idx[-1] + 1][idx - idx[0]]

    def velocities_x(self, t_from):
        """v_x of all discs in all trajectory frames with time >= t_from, flattened."""
        idx = self.frames_between(t_from)
        if len(idx) == 0:
            return np.zeros(0)
        return np.asarray(self.trajectory("velocity", idx)[:, :, 0]).ravel()

    # ---- profiles
    def profile_record(self, t=None, kind="contains"):
        """Index of a profile record: 'contains' t (nearest midpoint otherwise), 'before' (last
        window ending at or before t), 'after' (first window starting at or after t)."""
        p = self.profiles
        if p is None or len(p.get("time", [])) == 0:
            return None
        ws, we, tm = p["window_start"], p["window_end"], p["time"]
        if kind == "contains":
            inside = np.nonzero((ws <= t + 1e-9) & (we >= t - 1e-9))[0]
            return int(inside[0]) if len(inside) else int(np.argmin(np.abs(tm - t)))
        if kind == "before":
            j = np.nonzero(we <= t + 1e-9)[0]
            return int(j[-1]) if len(j) else None
        if kind == "after":
            j = np.nonzero(ws >= t - 1e-9)[0]
            return int(j[0]) if len(j) else None
        raise ValueError(kind)

    def bin_centres(self):
        e = self.profiles["bin_edges"]
        return 0.5 * (e[1:] + e[:-1])


# ---- the energy balance
ENERGY_IN_PLAY = ("dissipated_normal", "dissipated_tangential", "kinetic_translational",
                  "kinetic_rotational", "elastic")


def energy_residual(run):
    """Energy-balance residual of a run at every energy sample: (time, residual), two arrays.

        residual(t) = |E(t) - E(0)| / E_play(t)

    E is /observables/energy/total (T + T_r + E_el + U + E_dissipated, constant in exact
    arithmetic) and E(0) its first sample. The residual is RELATIVE TO THE ENERGY IN PLAY AT
    THE SAME SAMPLE, E_play(t) = |dissipated_normal| + |dissipated_tangential| +
    kinetic_translational + kinetic_rotational + elastic (the potential energy U is not in
    it; the dissipated energies are negative only where a reading lets friction do work): the definition of the simulator's own guard (guards.max_energy_residual, checked at
    every energy sample by the `record` lambda of advance_to_end in src/run/), so that a run
    that trips the guard has a residual above its limit here too. Samples with E_play <= 0
    (nothing moving or dissipated yet) are NaN, as the guard skips them. A run without energy
    output gives two empty arrays; a file cut short while its series were written uses their
    common length.
    """
    t, E = run.E("total")
    parts = [run.E(k)[1] for k in ENERGY_IN_PLAY]
    if len(E) == 0 or any(len(p) == 0 for p in parts):
        return np.zeros(0), np.zeros(0)
    n = min([len(E)] + [len(p) for p in parts])
    t, E = np.asarray(t[:n], dtype=float), np.asarray(E[:n], dtype=float)
    # the dissipated energies by size, as the guard counts them (negative when friction did work)
    in_play = np.sum([np.abs(np.asarray(p[:n], dtype=float)) for p in parts], axis=0)
    with np.errstate(all="ignore"):
        res = np.abs(E - E[0]) / np.where(in_play > 0, in_play, np.nan)
    return t, res


def max_energy_residual(run):
    """Largest energy_residual(run) over the run's energy samples (the definition is there):
    the number the simulator's guard compares with guards.max_energy_residual. NaN when the
    run has no energy samples with energy in play."""
    _, res = energy_residual(run)
    return float(np.nanmax(res)) if np.isfinite(res).any() else np.nan


# ---- the observables of one run, as summaries and sweeps report them
def observable_units(energy_times=(10, 30, 60)):
    """{column: unit} of observables(), in its column order."""
    units = {"N": "discs", "dt": "s", "end_time_s": "s", "mean_vx": "m/s"}
    units.update({f"T_{_time_label(t)}s": "J" for t in energy_times})
    units.update({"T_end": "J", "steady_reached": "-", "steady_time_s": "s", "kink_detected": "-",
                  "kink_step": "steps", "kink_time_s": "s", "h95_m": "m", "h50_m": "m",
                  "max_energy_residual": "of the energy in play"})
    return units


def _time_label(t):
    t = float(t)
    return str(int(t)) if t == int(t) else repr(t)


def observables(run, energy_times=(10, 30, 60), velocity_window=0.2):
    """The numbers a summary row holds for one run (NaN where the run has no such output):
      N, dt             discs, time step (s)
      end_time_s        the last energy sample's time (the last frame's without energies)
      mean_vx           mean v_x (m/s, negative = downhill) over all discs and all trajectory
                        frames in the last `velocity_window` fraction of the frames' time span
      T_<t>s            translational kinetic energy (J) at each of `energy_times` (s),
                        interpolated; NaN when the run did not reach t
      T_end             translational kinetic energy at the last energy sample
      steady_reached, steady_time_s, kink_detected, kink_step, kink_time_s
                        the regime markers (/observables/regime); -1 / NaN when not detected
      h95_m, h50_m      heights below which 95 % / 50 % of the disc centres lie, last frame (m)
      max_energy_residual   max_energy_residual(run)
    """
    row = {c: np.nan for c in observable_units(energy_times)}
    row.update(N=run.N, dt=run.dt, end_time_s=run.end_time)
    if len(run.traj_time):
        t0, t1 = run.traj_time[0], run.traj_time[-1]
        v = run.velocities_x(t1 - float(velocity_window) * (t1 - t0))
        row["mean_vx"] = float(v.mean()) if len(v) and np.isfinite(v).all() else np.nan
        _, pos, _, _ = run.frame(len(run.traj_time) - 1)
        h = pos[:, 1]
        if np.isfinite(h).all():
            row["h95_m"] = float(np.percentile(h, 95))
            row["h50_m"] = float(np.median(h))
    for t in energy_times:
        row[f"T_{_time_label(t)}s"] = run.energy_at("kinetic_translational", float(t))
    _, T = run.E("kinetic_translational")
    row["T_end"] = float(T[-1]) if len(T) else np.nan
    rg = run.regime
    row["steady_reached"] = bool(rg.get("steady_reached", False))
    row["steady_time_s"] = float(rg.get("steady_time_s", np.nan)) if row["steady_reached"] else np.nan
    row["kink_detected"] = bool(rg.get("kink_detected", False))
    row["kink_step"] = int(rg.get("kink_step", -1)) if row["kink_detected"] else -1
    row["kink_time_s"] = float(rg.get("kink_time_s", np.nan)) if row["kink_detected"] else np.nan
    row["max_energy_residual"] = max_energy_residual(run)
    return row


def run_status(path):
    """/parameters/run_status status of a file (completed, steady_state, numerical_failure,
    interrupted, ...) without reading the rest; "unknown" when the file has none. Raises
    when the file cannot be read."""
    with h5py.File(path, "r") as f:
        rs = f.get("/parameters/run_status")
        return _s(rs.attrs.get("status", "unknown")) if rs is not None else "unknown"


def load(path):
    try:
        return Run(path)
    except Exception as exc:  # unreadable file: report, don't crash a batch
        print(f"warning: cannot read {path}: {exc}")
        return None


def load_cases(out, include_interrupted=False, runs="runs"):
    """{case: [Run sorted by seed]} from OUT/<runs>/<case>/seed<k>.h5 (runs: "runs", or
    "runs/<reading>" for the readings sweep); interrupted runs (a batch stopped by hand) are
    left out unless include_interrupted."""
    cases = {}
    for d in sorted(glob.glob(os.path.join(out, runs, "*"))):
        if not os.path.isdir(d):
            continue
        runs = [load(p) for p in glob.glob(os.path.join(d, "seed*.h5"))]
        runs = [r for r in runs if r is not None]
        skipped = [r for r in runs if r.status == "interrupted" and not include_interrupted]
        for r in skipped:
            print(f"note: leaving out {r.path} (status interrupted: a stopped batch, not a result)")
        runs = [r for r in runs if r not in skipped]
        runs.sort(key=lambda r: (r.seed is None, r.seed))
        if runs:
            cases[os.path.basename(d)] = runs
    return cases


def common_series(runs, name, per_disc=False):
    """Time grid of the longest run and an array (runs, times) of energy `name`, NaN-padded."""
    series = [r.E(name) for r in runs]
    series = [(t, v / (r.N if per_disc and r.N else 1)) for (t, v), r in zip(series, runs)]
    if not series or max(len(t) for t, _ in series) == 0:
        return np.zeros(0), np.zeros((0, 0))
    tg = max((t for t, _ in series), key=len)
    Y = np.full((len(series), len(tg)), np.nan)
    for i, (t, v) in enumerate(series):
        if len(t) == 0:
            continue
        m = tg <= t[-1] + 1e-9
        Y[i, m] = np.interp(tg[m], t, v)
    return tg, Y


def quartiles(a, axis=0):
    a = np.asarray(a, dtype=float)
    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return (np.nanpercentile(a, 25, axis=axis), np.nanmedian(a, axis=axis),
                    np.nanpercentile(a, 75, axis=axis))


def read_wall(out, case, seed):
    """Wall time (s) of a run: from its sweep record (OUT/records/<case>/seed<k>.json, written by
    scripts/sweep: the attempts since the run last started from step 0, resumes added), else its
    .wall file, else the simulator's own "in X s" log line. A case whose runs folder is a link
    into another sweep's folder (reproduce-paper.sh's gear case) is read from that sweep."""
    import json
    runs = os.path.realpath(os.path.join(out, "runs", case))
    roots = [os.path.dirname(os.path.dirname(runs)), out]
    for root in roots:
        try:
            with open(os.path.join(root, "records", case, f"seed{seed}.json")) as f:
                attempts = json.load(f).get("attempts", [])
        except (OSError, ValueError):
            continue
        first = max([i for i, a in enumerate(attempts) if a.get("action") in ("fresh", "rerun")] or [0])
        walls = [a.get("wall_s") for a in attempts[first:] if a.get("wall_s") is not None]
        if walls:
            return float(sum(walls))
    base = os.path.join(out, "logs", case, f"seed{seed}")
    for ext, pat in ((".wall", r"wall_s=([\d.]+)"), (".log", r"steps in ([\d.]+) s")):
        try:
            m = re.search(pat, open(base + ext).read())
            if m:
                return float(m.group(1))
        except OSError:
            pass
    return np.nan


def _main(argv):
    if len(argv) == 3 and argv[1] == "status":
        try:
            print(run_status(argv[2]))
        except Exception as exc:  # noqa: BLE001 (any h5py/OS error: the caller says "unreadable")
            print(f"chute_data: cannot read {argv[2]}: {exc}", file=sys.stderr)
            return 1
        return 0
    print(__doc__.split("Command line (for shell scripts):")[1].rstrip(), file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(_main(sys.argv))
