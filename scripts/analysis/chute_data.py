"""Readers for chute-sim HDF5 outputs, shared by paper_figures.py, paper_claims.py and summarize.py.

Needs h5py and numpy (use /usr/bin/python3). Every reader tolerates missing groups (a run that
stopped early, or a scene with an observable turned off) and returns None / NaN for them.
"""
import glob
import os
import re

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

    def velocities_x(self, t_from):
        """v_x of all discs in all trajectory frames with time >= t_from, flattened."""
        idx = np.nonzero(self.traj_time >= t_from)[0]
        if len(idx) == 0:
            return np.zeros(0)
        with h5py.File(self.path, "r") as f:
            v = f["/particles/flow/velocity/value"][idx[0]:idx[-1] + 1, :, 0]
        return np.asarray(v).ravel()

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


def load(path):
    try:
        return Run(path)
    except Exception as exc:  # unreadable file: report, don't crash a batch
        print(f"warning: cannot read {path}: {exc}")
        return None


def load_cases(out, include_interrupted=False):
    """{case: [Run sorted by seed]} from OUT/runs/<case>/seed<k>.h5; interrupted runs (a batch
    stopped by hand) are left out unless include_interrupted."""
    cases = {}
    for d in sorted(glob.glob(os.path.join(out, "runs", "*"))):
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
    """Wall time (s) of a run from its .wall file, else the simulator's own "in X s" log line."""
    base = os.path.join(out, "logs", case, f"seed{seed}")
    for ext, pat in ((".wall", r"wall_s=([\d.]+)"), (".log", r"steps in ([\d.]+) s")):
        try:
            m = re.search(pat, open(base + ext).read())
            if m:
                return float(m.group(1))
        except OSError:
            pass
    return np.nan
