#!/usr/bin/python3
"""chute-sim vs LAMMPS on the paper's smooth-bed chute. Entry point: scripts/benchmark.sh.

What it does (every number it prints is measured in this run):
  1. settle: chute-sim runs the paper's scene (configs/paper-smooth-20.yaml: 400 discs, smooth
     bed, 20 deg) from its lattice with velocity Verlet, dt = 5e-4 s, for --settle seconds; the
     last frame is a dense, flowing packing.
  2. starts: that frame tiled K times along x (bench/make_start.py) gives N = 400 K discs on a
     chute K times as long (same height, same discs per length). chute-sim writes the state it
     starts from (0-step run), and bench/lammps/make_data.py turns that file into the LAMMPS data
     file, so both codes start from the identical state.
  3. LAMMPS neighbour skin: a few values tried at N = 4000, the fastest kept (fair to the peer).
  4. comparison per N (400, 4000, 40000): same start, same N, same dt, same number of steps,
     runs alternating within each repetition:
       dt = 5e-4 s: LAMMPS 1 rank, LAMMPS 2 ranks, chute-sim velocity-verlet
       dt = 5e-5 s: LAMMPS 1 rank, LAMMPS 2 ranks, chute-sim gear-3/16 (Gear is unstable at 5e-4)
     particle-steps/s = N_flow x steps / loop wall time (LAMMPS: its "Loop time"; chute-sim: its
     own run timer, which starts after the initial state is built). Bed discs are not counted.
  5. energy check: kinetic energy (translational + rotational) sampled at the same steps in both
     codes; run means compared against the seed-to-seed scatter (the scene settled from lattices
     with other seeds, same run; N = 400).
  6. chute-sim alone: N = 10^6, each run right after an N = 4000 run (their ratio is the
     flatness, median over the pairs), cost per particle-step vs N, peak RSS per disc (getrusage
     of the child), per-effect costs, and a profile by phase (perf, when it works here).
Outputs: report.md and results.csv in --out (default /tmp/chute-bench), plus every log/file.
"""
import argparse
import csv
import datetime
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import time

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts", "tools"))
import h5same  # noqa: E402
import onset_scan  # noqa: E402
from accuracy_cost import AccuracyCost  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "configs", "paper-smooth-20.yaml")
DECK = os.path.join(ROOT, "bench", "lammps", "in.chute")
MAKE_DATA = os.path.join(ROOT, "bench", "lammps", "make_data.py")
MAKE_START = os.path.join(ROOT, "bench", "make_start.py")
PY = "/usr/bin/python3"
DT_VERLET = 5e-4
DT_GEAR = 5e-5


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def run_child(cmd, stdout_path=None, cwd=None, sigterm_after=None):
    """Runs cmd; returns (returncode, wall s, cpu s, peak RSS bytes).

    Peak RSS is the child's VmHWM from /proc, polled every 20 ms (the last reading before it
    exits). getrusage's ru_maxrss is not used: on Linux a child starts from its parent's
    high-water mark (here a Python process with numpy and h5py, ~50 MB). sigterm_after: seconds
    after which the child gets SIGTERM (chute-sim then checkpoints and exits 5).
    """
    out = open(stdout_path, "w") if stdout_path else subprocess.DEVNULL
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=cwd)
    hwm = 0
    signalled = False
    while True:
        if sigterm_after is not None and not signalled and time.perf_counter() - t0 > sigterm_after:
            p.send_signal(15)
            signalled = True
        pid, status, ru = os.wait4(p.pid, os.WNOHANG)
        if pid != 0:
            break
        try:
            with open(f"/proc/{p.pid}/status") as st:
                for line in st:
                    if line.startswith("VmHWM:"):
                        hwm = max(hwm, int(line.split()[1]) * 1024)
        except OSError:
            pass
        time.sleep(0.02)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if stdout_path:
        out.close()
    return p.returncode, wall, ru.ru_utime + ru.ru_stime, hwm


class Bench:
    def __init__(self, a):
        self.a = a
        self.out = a.out
        os.makedirs(self.out, exist_ok=True)
        self.rows = []  # every timed run
        self.two_cores_built = False  # bench/two_cores.cpp, built once per benchmark (measure_two_cores)
        self.chute = a.chute_sim
        self.lmp = a.lmp
        self.lmp_native = a.lmp_native  # LAMMPS built for this machine (bench/lammps/build_native.sh), or None
        self.mpirun = shutil.which("mpirun")
        self.starts = {}  # N -> (start h5, length_R)
        self.lammps_in = {}  # N -> (data, pair)
        self.skin = None
        self.notes = []

    # ---------------------------------------------------------------- chute-sim
    def chute_cmd(self, n, integrator, dt, steps, out_h5, energy_interval=0, trajectory_interval=0, extra=(),
                  threads=1, scene=SCENE):
        start, length_r = self.starts[n]
        cmd = [self.chute, "run", scene, "--overwrite", "-o", out_h5, "--threads", str(threads),
               "--set", "initial.kind=file", "--set", f"initial.file={start}",
               "--set", f"chute.length_R={length_r!r}",
               "--set", f"integration.integrator={integrator}", "--set", f"integration.dt={dt!r}",
               "--set", f"integration.steps={steps}",
               "--set", f"output.energy_interval={energy_interval}",
               "--set", f"output.trajectory_interval={trajectory_interval}",
               "--set", f"output.flush_interval={max(steps, 1)}"]
        for e in extra:
            cmd += ["--set", e]
        return cmd

    def run_chute(self, n, integrator, dt, steps, tag, energy_interval=0, trajectory_interval=0, extra=(), keep=False,
                  threads=1, scene=SCENE):
        out_h5 = os.path.join(self.out, "runs", f"{tag}.h5")
        logf = os.path.join(self.out, "runs", f"{tag}.log")
        cmd = self.chute_cmd(n, integrator, dt, steps, out_h5, energy_interval, trajectory_interval, extra, threads,
                             scene)
        rc, wall, cpu, rss = run_child(cmd, logf)
        text = open(logf).read()
        m = re.search(r"completed: (\d+) steps in ([0-9.]+) s", text)
        if rc != 0 or not m:
            raise SystemExit(f"chute-sim run {tag} failed (exit {rc}):\n{' '.join(cmd)}\n{text}")
        loop = float(m.group(2))
        # the log gives the loop time to 10 ms; its steps/s has more digits for short runs
        ms = re.search(r"completed: \d+ steps in [0-9.]+ s \(([0-9.]+) steps/s", text)
        if ms and float(ms.group(1)) > 0:
            loop = int(m.group(1)) / float(ms.group(1))
        row = dict(code="chute-sim", variant=integrator, ranks=1, N=n, dt=dt, steps=steps, tag=tag,
                   loop_s=loop, wall_s=wall, cpu_s=cpu, rss_bytes=rss, pss=n * steps / loop if loop > 0 else float("nan"),
                   energy_interval=energy_interval, trajectory_interval=trajectory_interval,
                   extra=" ".join(extra))
        if not keep and trajectory_interval == 0 and energy_interval == 0:
            os.remove(out_h5)
        return row, out_h5

    # ---------------------------------------------------------------- LAMMPS
    def run_lammps(self, n, dt, steps, ranks, tag, skin=None, thermo=0, inputs=None, binary=None, threads=1,
                   angle=20, gravity=9.81):
        """binary: the LAMMPS to run (default: Debian's); threads > 1: OpenMP threads (-sf omp)."""
        data, pair = inputs if inputs else self.lammps_in[n]
        logf = os.path.join(self.out, "runs", f"{tag}.lmp.log")
        cmd = [binary or self.lmp, "-in", DECK, "-log", "none", "-screen", "none", "-nocite",
               "-var", "data", data, "-var", "pair", pair, "-var", "dt", repr(dt), "-var", "steps", str(steps),
               "-var", "angle", str(angle), "-var", "g", str(gravity), "-var", "skin", repr(skin if skin else self.skin),
               "-var", "thermo", str(thermo)]
        if threads > 1:
            cmd += ["-sf", "omp", "-pk", "omp", str(threads)]
        cmd[cmd.index("-log") + 1] = logf
        if ranks > 1:
            # yield_when_idle: a waiting rank gives its core away instead of spinning, which is what
            # a shared 2-core machine needs (spinning ranks starve their partner when other jobs run)
            cmd = [self.mpirun, "-np", str(ranks), "--oversubscribe", "--bind-to", "none",
                   "--mca", "mpi_yield_when_idle", "1"] + \
                  (["--allow-run-as-root"] if os.geteuid() == 0 else []) + cmd
        env_threads = os.environ.get("OMP_NUM_THREADS")
        os.environ["OMP_NUM_THREADS"] = str(threads)
        try:
            rc, wall, cpu, rss = run_child(cmd, logf + ".out")
        finally:
            if env_threads is None:
                os.environ.pop("OMP_NUM_THREADS", None)
            else:
                os.environ["OMP_NUM_THREADS"] = env_threads
        text = open(logf).read() if os.path.exists(logf) else ""
        m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
        if rc != 0 or not m:
            raise SystemExit(f"LAMMPS run {tag} failed (exit {rc}):\n{' '.join(cmd)}\n{text[-3000:]}\n"
                             f"{open(logf + '.out').read()[-2000:]}")
        loop = float(m.group(1))
        phases = {}
        for name in ("Pair", "Neigh", "Comm", "Output", "Modify", "Other"):
            mm = re.search(rf"^{name}\s+\|.*?\|\s*([0-9.]+)\s*$", text, re.M)
            if mm:
                phases[name] = float(mm.group(1))
        builds = re.search(r"Neighbor list builds = (\d+)", text)
        row = dict(code="lammps" if binary in (None, self.lmp) else "lammps-native", variant="nve/sphere",
                   ranks=ranks, threads=threads, N=n, dt=dt, steps=steps, tag=tag,
                   loop_s=loop, wall_s=wall, cpu_s=cpu, rss_bytes=rss, pss=n * steps / loop if loop > 0 else float("nan"),
                   energy_interval=thermo, trajectory_interval=0, extra=f"skin={skin if skin else self.skin}",
                   neigh_builds=int(builds.group(1)) if builds else -1,
                   phases=";".join(f"{k}={v:.1f}%" for k, v in phases.items()))
        return row, logf

    @staticmethod
    def lammps_ke(logf):
        steps, ke = [], []
        on = False
        for line in open(logf):
            if line.startswith("Step Time c_ke v_kerot"):
                on = True
                continue
            if on:
                parts = line.split()
                if len(parts) == 4 and parts[0].isdigit():
                    steps.append(int(parts[0]))
                    ke.append(float(parts[2]) + float(parts[3]))
                else:
                    on = False
        return np.array(steps), np.array(ke)

    @staticmethod
    def chute_ke(h5):
        with h5py.File(h5, "r") as f:
            e = f["observables/energy"]
            return (e["kinetic_translational/step"][:],
                    e["kinetic_translational/value"][:] + e["kinetic_rotational/value"][:])

    # ---------------------------------------------------------------- set-up
    def settle(self, seed=1):
        settle_h5 = os.path.join(self.out, "settle.h5" if seed == 1 else f"settle-seed{seed}.h5")
        steps = int(round(self.a.settle / DT_VERLET))
        cmd = [self.chute, "run", SCENE, "-q", "--overwrite", "-o", settle_h5, "--set", f"seed={seed}",
               "--set", "integration.integrator=velocity-verlet", "--set", f"integration.dt={DT_VERLET!r}",
               "--set", f"integration.steps={steps}", "--set", f"output.trajectory_interval={steps}",
               "--set", "output.energy_interval=1000"]
        rc, wall, _, _ = run_child(cmd, settle_h5 + ".log")
        if rc != 0:
            raise SystemExit("settling run failed: " + open(settle_h5 + ".log").read())
        log(f"settle (seed {seed}): {self.a.settle} s of the paper's scene in {wall:.1f} s wall")
        return settle_h5

    def make_start(self, settle_h5, n):
        k = n // 400
        start = os.path.join(self.out, "starts", f"start-{n}.h5")
        res = subprocess.run([PY, MAKE_START, settle_h5, str(k), start], check=True, capture_output=True, text=True)
        length_r = float(res.stdout.split()[1])
        self.starts[n] = (start, length_r)
        # chute-sim's own initial state (frame 0 and bed) -> LAMMPS data file.
        init_h5 = os.path.join(self.out, "starts", f"init-{n}.h5")
        cmd = self.chute_cmd(n, "velocity-verlet", DT_VERLET, 0, init_h5, trajectory_interval=1)
        rc, _, _, _ = run_child(cmd, init_h5 + ".log")
        if rc != 0:
            raise SystemExit(open(init_h5 + ".log").read())
        if n <= self.a.max_lammps_n:
            data = os.path.join(self.out, "starts", f"data-{n}.lmp")
            pair = os.path.join(self.out, "starts", f"pair-{n}.in")
            subprocess.run([PY, MAKE_DATA, init_h5, data, pair], check=True, capture_output=True)
            self.lammps_in[n] = (data, pair)
        with h5py.File(init_h5, "r") as f:
            nbed = f["particles/bed/position"].shape[0]
            length = float(f["parameters"].attrs["chute_length_m"])
        os.remove(init_h5) if n > self.a.max_lammps_n else None
        return nbed, length

    def tune_skin(self):
        n = 4000 if 4000 in self.lammps_in else min(self.lammps_in)
        steps = max(200, int(self.a.work / 4 / n))
        best = None
        results = []
        for skin in self.a.skins:
            rates = []
            for r in range(self.a.skin_reps):
                row, _ = self.run_lammps(n, DT_VERLET, steps, 1, f"skin-{skin}-{r}", skin=skin)
                row["variant"] = "skin-tuning"
                self.rows.append(row)
                rates.append(row["pss"])
            rate = max(rates)
            results.append((skin, rate, row["neigh_builds"]))
            if best is None or rate > best[1]:
                best = (skin, rate)
        self.skin = best[0]
        self.skin_table = results
        self.skin_n, self.skin_steps = n, steps
        log(f"LAMMPS skin: {results} -> {self.skin} m")

    # ---------------------------------------------------------------- measurements
    def compare(self):
        self.energy_files = {}
        for n in self.a.sizes:
            steps = max(100, int(self.a.work / n))
            thermo = max(1, steps // 20)
            for dt, chute_integrator in ((DT_VERLET, "velocity-verlet"), (DT_GEAR, "gear-3/16")):
                # (code, MPI ranks, OpenMP threads); the native build on 2 cores both ways
                runs = [("lammps", 1, 1), ("chute", 1, 1), ("lammps", 2, 1)]
                if self.lmp_native:
                    runs += [("native", 1, 1), ("native", 2, 1), ("native", 1, 2)]
                for rep in range(self.a.reps):
                    order = runs[rep % len(runs):] + runs[:rep % len(runs)]
                    for code, ranks, threads in order:
                        tag = f"N{n}-dt{dt:g}-{code}{ranks}x{threads}-r{rep}"
                        if code in ("lammps", "native"):
                            if ranks > 1 and not self.mpirun:
                                continue
                            # 2 cores: a quarter of the steps (same start; the rate is what counts),
                            # so that a contended 2-rank run cannot eat the time budget
                            row, logf = self.run_lammps(n, dt, steps if ranks * threads == 1 else max(100, steps // 4),
                                                        ranks, tag, thermo=thermo,
                                                        binary=self.lmp_native if code == "native" else None,
                                                        threads=threads)
                            if code == "lammps" and ranks == 1 and rep == 0:
                                self.energy_files[(n, dt, "lammps")] = self.lammps_ke(logf)
                        else:
                            row, h5 = self.run_chute(n, chute_integrator, dt, steps, tag, energy_interval=thermo)
                            if rep == 0:
                                self.energy_files[(n, dt, "chute")] = self.chute_ke(h5)
                            os.remove(h5)
                        row["group"] = "compare"
                        self.rows.append(row)
                        log(f"  {tag}: {row['pss']:.3g} particle-steps/s ({row['loop_s']:.1f} s)")
        # seed-to-seed scatter (N = 400): the same scene settled from lattices with other seeds,
        # then the same run; the spread of the run means is the natural scatter of the level.
        self.replicas = {DT_VERLET: [], DT_GEAR: []}
        n = min(self.a.sizes)
        saved = self.starts[n]
        for r in range(self.a.replicas):
            seed = r + 2
            settle_h5 = self.settle(seed)
            start = os.path.join(self.out, "starts", f"seed{seed}-400.h5")
            subprocess.run([PY, MAKE_START, settle_h5, "1", start], check=True, capture_output=True)
            self.starts[n] = (start, saved[1])
            for dt, integ in ((DT_VERLET, "velocity-verlet"), (DT_GEAR, "gear-3/16")):
                steps = max(100, int(self.a.work / n))
                thermo = max(1, steps // 20)
                row, h5 = self.run_chute(n, integ, dt, steps, f"seed{seed}-{integ.replace('/', '')}",
                                         energy_interval=thermo)
                s, ke = self.chute_ke(h5)
                os.remove(h5)
                self.replicas[dt].append(float(ke.mean()))
        self.starts[n] = saved

    def chute_alone(self):
        # N = 10^6, each run paired with an N = 4000 run just before it (same integrator, no
        # energies in either): the flatness is the median of the pairs' ratios, so that a change
        # of the machine's speed between the comparisons and these runs does not enter it. The
        # N = 4000 run does as many particle-steps as the 10^6 run, so that both last about as
        # long and a slow spell of the machine is as likely to fall into either.
        n = self.a.big_n
        ref_n = 4000
        ref_steps = max(100, int(n * self.a.big_steps / ref_n))
        for integ, dt in (("velocity-verlet", DT_VERLET), ("gear-3/16", DT_GEAR)):
            for rep in range(self.a.big_reps):
                row, h5 = self.run_chute(ref_n, integ, dt, ref_steps, f"N{ref_n}-{integ.replace('/', '')}-flat-r{rep}")
                row["group"] = "flat-ref"
                self.rows.append(row)
                row, _ = self.run_chute(n, integ, dt, self.a.big_steps, f"N{n}-{integ.replace('/', '')}-r{rep}")
                row["group"] = "big"
                self.rows.append(row)
                log(f"  N={n} {integ}: {row['pss']:.3g} particle-steps/s, peak RSS {row['rss_bytes'] / n:.0f} B/disc; "
                    f"N={ref_n} just before: {self.rows[-2]['pss']:.3g}")
        if self.a.resume_memory:
            self.resume_memory()
        # baseline RSS: the smallest run of the same binary
        row, _ = self.run_chute(400, "velocity-verlet", DT_VERLET, 10, "rss-baseline-400")
        self.rss_baseline = row["rss_bytes"]

    def resume_memory(self):
        # Peak RSS of `run --resume` at N = 10^6: a run checkpointing every 50 steps is stopped
        # by SIGTERM (it writes a checkpoint and exits 5), then resumed to its end.
        n = self.a.big_n
        self.resume_rows = []
        for integ, dt in (("velocity-verlet", DT_VERLET), ("gear-3/16", DT_GEAR)):
            tag = f"N{n}-{integ.replace('/', '')}-resume"
            out_h5 = os.path.join(self.out, "runs", f"{tag}.h5")
            cmd = self.chute_cmd(n, integ, dt, 400, out_h5, extra=("output.flush_interval=50",))
            rc, _, _, rss_run = run_child(cmd, os.path.join(self.out, "runs", f"{tag}-stopped.log"),
                                             sigterm_after=self.a.resume_stop_after)
            row = dict(variant=integ, stopped_rc=rc, rss_stopped=rss_run, rss_resume=None, resume_rc=None)
            if rc == 5:
                rc2, _, _, rss = run_child([self.chute, "run", "--resume", out_h5],
                                               os.path.join(self.out, "runs", f"{tag}-resumed.log"))
                row.update(resume_rc=rc2, rss_resume=rss)
                log(f"  N={n} {integ} resume: exit {rc2}, peak RSS {rss / n:.0f} B/disc "
                    f"(the stopped run: {rss_run / n:.0f} B/disc)")
            else:
                log(f"  N={n} {integ}: the run to resume exited {rc}, not 5; resume not measured")
            self.resume_rows.append(row)
            if os.path.exists(out_h5):
                os.remove(out_h5)

    def effects(self):
        n = self.a.effect_n
        steps = max(100, int(self.a.work / n))  # runs of about a second: shorter ones scatter by 30 %
        variants = [(name, extra, ei, ti, SCENE) for name, extra, ei, ti in [
            ("frictionless", ["effects.friction=none"], 0, 0),
            ("frictional (Haff-Werner + rotation)", [], 0, 0),
            ("frictional, clamped normal force", ["effects.clamp_normal_force=true"], 0, 0),
            ("frictional + energies every 100 steps", [], 100, 0),
            ("frictional + trajectories every 100 steps", [], 0, 100),
            ("frictional + trajectories + energies every 100 steps", [], 100, 100),
            # the paper's observables as configs/reproduce/ has them at dt 1e-3 s, in steps of this dt
            ("frictional + profiles every 100 steps", ["profiles.interval=100", "profiles.average=50"], 0, 0),
            ("frictional + clusters (pairs checked every step)",
             ["clusters.interval=1000", "clusters.min_steps=10000", "clusters.check_interval=1"], 0, 0),
            ("frictional + clusters + profiles + trajectories + energies",
             ["clusters.interval=1000", "clusters.min_steps=10000", "clusters.check_interval=1",
              "profiles.interval=100", "profiles.average=50"], 100, 100),
        ]] + [(name, extra, 0, 0, scene) for name, extra, scene in self.law_variants()]
        self.effect_rows = {name: [] for name, *_ in variants}
        for rep in range(self.a.effect_reps):
            for name, extra, ei, ti, scene in (variants if rep % 2 == 0 else variants[::-1]):
                for integ, dt in (("velocity-verlet", DT_VERLET),):
                    tag = f"effect-{len(self.effect_rows[name])}-{abs(hash(name)) % 10000}-r{rep}"
                    row, h5 = self.run_chute(n, integ, dt, steps, tag, energy_interval=ei, trajectory_interval=ti,
                                             extra=extra, scene=scene)
                    if os.path.exists(h5):
                        row["output_bytes"] = os.path.getsize(h5)
                        os.remove(h5)
                    row["group"] = "effect"
                    row["variant"] = name
                    self.rows.append(row)
                    self.effect_rows[name].append(row)
        self.effect_steps = steps

    def scene_without(self, key):
        """The bench scene without its contact.KEY line: hertz_tsuji takes contact.restitution and must
        not get gamma_N, cundall_strack must not get gamma_S; --set cannot remove a key."""
        path = os.path.join(self.out, f"scene-no-{key}.yaml")
        lines = open(SCENE).read().splitlines(keepends=True)
        kept = [ln for ln in lines if not ln.strip().startswith(f"{key}:")]
        if len(kept) != len(lines) - 1:
            raise SystemExit(f"{SCENE}: expected exactly one {key} line")
        with open(path, "w") as f:
            f.write(f"# derived by bench/run_bench.py from {os.path.relpath(SCENE, ROOT)}: contact.{key} removed\n")
            f.writelines(kept)
        return path

    def law_variants(self):
        # the contact laws beyond the paper's, on the same scene and start; k_T = 20 N/m is about 2/7
        # of the Hertz law's tangent stiffness 1.5 k_N xi^0.5 at xi ~ 0.2-0.3 m (one to a few disc
        # weights on a contact), tangential spring period 2 pi sqrt(M_eff / k_T) ~ 1 s >> dt
        a = self.a
        no_gn = self.scene_without("gamma_N")
        no_gs = self.scene_without("gamma_S")
        cs = ["effects.friction=cundall_strack", f"contact.k_T={a.k_t!r}"]
        roll = ["effects.rolling_resistance=constant_torque", f"contact.mu_R={a.mu_r!r}"]
        return [
            ("linear spring-dashpot (k_N 100 N/m, gamma_N 1000/s) + Haff-Werner", ["contact.normal_law=linear"], SCENE),
            ("Hertz-Tsuji (restitution 0.5) + Haff-Werner", ["contact.normal_law=hertz_tsuji",
                                                           "contact.restitution=0.5"], no_gn),
            (f"Hertz + Cundall-Strack (k_T {a.k_t:g} N/m, gamma_T 0)", cs, no_gs),
            (f"Hertz + Cundall-Strack + rolling constant_torque (mu_R {a.mu_r:g})", cs + roll, no_gs),
            (f"Hertz + Haff-Werner + rolling constant_torque (mu_R {a.mu_r:g})", roll, SCENE),
        ]

    def history_compare(self):
        """Cundall-Strack (chute-sim) vs LAMMPS pair granular ... tangential linear_history, same start,
        same dt, single thread; runs alternating within each repetition; KE sampled in both."""
        n = self.a.history_n
        dt = DT_VERLET
        steps = max(100, int(self.a.work / n))
        thermo = max(1, steps // 20)
        extra = ("effects.friction=cundall_strack", f"contact.k_T={self.a.k_t!r}")
        init_h5 = os.path.join(self.out, "starts", f"init-cs-{n}.h5")
        self.history_scene = self.scene_without("gamma_S")
        cmd = self.chute_cmd(n, "velocity-verlet", dt, 0, init_h5, trajectory_interval=1, extra=extra,
                             scene=self.history_scene)
        rc, _, _, _ = run_child(cmd, init_h5 + ".log")
        if rc != 0:
            raise SystemExit(open(init_h5 + ".log").read())
        data = os.path.join(self.out, "starts", f"data-cs-{n}.lmp")
        pair = os.path.join(self.out, "starts", f"pair-cs-{n}.in")
        subprocess.run([PY, MAKE_DATA, init_h5, data, pair], check=True, capture_output=True)
        self.history_pair = open(pair).read()
        self.history_rows = []
        self.history_ke = {}
        self.history_steps = steps
        for rep in range(self.a.reps):
            for code in (("lammps", "chute") if rep % 2 == 0 else ("chute", "lammps")):
                tag = f"cs-N{n}-{code}-r{rep}"
                if code == "lammps":
                    row, logf = self.run_lammps(n, dt, steps, 1, tag, thermo=thermo, inputs=(data, pair))
                    row["variant"] = "linear_history"
                    if rep == 0:
                        self.history_ke["lammps"] = self.lammps_ke(logf)
                else:
                    row, h5 = self.run_chute(n, "velocity-verlet", dt, steps, tag, energy_interval=thermo, extra=extra,
                                             scene=self.history_scene)
                    row["variant"] = "cundall_strack"
                    if rep == 0:
                        self.history_ke["chute"] = self.chute_ke(h5)
                    os.remove(h5)
                row["group"] = "history"
                self.rows.append(row)
                self.history_rows.append(row)
                log(f"  {tag}: {row['pss']:.3g} particle-steps/s ({row['loop_s']:.1f} s)")

    def measure_two_cores(self, repetitions=7):
        """bench/two_cores.cpp: the two-thread speed-up of a compute-bound, a bandwidth-bound and a
        cache-bound loop, best of `repetitions`."""
        exe = os.path.join(self.out, "two_cores")
        if not self.two_cores_built:
            self.two_cores_built = True
            subprocess.run(["g++", "-O3", "-march=native", "-fopenmp", os.path.join(ROOT, "bench", "two_cores.cpp"),
                            "-o", exe], check=True)
        text = subprocess.run([exe, str(repetitions)], check=True, capture_output=True, text=True).stdout
        up = re.findall(r"speed-up ([0-9.]+)", text)
        log(f"  two cores ({repetitions}): {text.strip()}")
        return text, {"compute": float(up[0]), "bandwidth": float(up[1]), "cache": float(up[2])}

    def threads(self):
        # --threads 1 vs 2 on the largest compared size, alternating; outputs must not differ.
        text, self.two_core_limit = self.measure_two_cores()
        self.notes.append("two_cores: " + text.strip().replace("\n", "; "))
        n = max(self.a.sizes)
        self.thread_rows = {}
        self.probe_rows = {}  # per integrator: the probes' speed-ups next to each repetition
        for integ, dt in (("velocity-verlet", DT_VERLET), ("gear-3/16", DT_GEAR)):
            steps = max(100, int(self.a.work / n))
            for rep in range(self.a.reps):
                self.probe_rows.setdefault(integ, []).append(self.measure_two_cores(1)[1])
                for t in ((1, 2) if rep % 2 == 0 else (2, 1)):
                    row, h5 = self.run_chute(n, integ, dt, steps, f"threads-{integ.replace('/', '')}-t{t}-r{rep}",
                                             energy_interval=max(1, steps // 10), trajectory_interval=steps,
                                             keep=True, threads=t)
                    row["group"] = "threads"
                    row["threads"] = t
                    self.rows.append(row)
                    self.thread_rows.setdefault((integ, t), []).append((row, h5))
            a, b = self.thread_rows[(integ, 1)][0][1], self.thread_rows[(integ, 2)][0][1]
            # every energy series and the final frame's particles (trajectory_interval = steps)
            differences = h5same.same_files(a, b, ["/observables/energy", "/particles"])
            self.notes.append(f"threads, {integ}: /observables/energy and /particles of --threads 1 and 2 "
                              f"{'identical (h5same)' if not differences else 'DIFFER: ' + '; '.join(differences)}")
            for (i, t), rs in self.thread_rows.items():
                if i == integ:
                    for _, h in rs:
                        if os.path.exists(h):
                            os.remove(h)

    def profile(self):
        self.profiles = {}
        if not shutil.which("perf"):
            self.notes.append("perf not installed: no profile by phase")
            return
        for n, integ, dt, steps in self.a.profile_runs:
            data = os.path.join(self.out, "runs", f"perf-{n}-{integ.replace('/', '')}.data")
            out_h5 = os.path.join(self.out, "runs", f"perf-{n}.h5")
            if n not in self.starts:
                continue
            cmd = ["perf", "record", "-F", "2000", "-o", data, "--"] + \
                self.chute_cmd(n, integ, dt, steps, out_h5, energy_interval=self.a.profile_energy_interval)
            rc, wall, _, _ = run_child(cmd, data + ".log")
            if rc != 0:
                self.notes.append(f"perf record failed (exit {rc}): {open(data + '.log').read()[-300:]}")
                return
            rep = subprocess.run(["perf", "report", "-i", data, "--no-children", "--stdio", "--sort", "dso,symbol"],
                                 capture_output=True, text=True).stdout
            os.remove(out_h5) if os.path.exists(out_h5) else None
            self.profiles[(n, integ)] = (classify(rep), steps)


def strip_templates(s):
    out, depth = [], 0
    for ch in s:
        if ch == "<":
            depth += 1
        elif ch == ">":
            depth = max(0, depth - 1)
        elif depth == 0:
            out.append(ch)
    return "".join(out)


PHASES = [
    "neighbour-list builds (cell list, pair lists)",
    "pair responses: distances, kinematics and the law for every candidate pair, and the block's "
    "tallies (ChuteForces::respond_pairs / respond_block, SIMD; block_tally; bed_pairs_before; far "
    "pairs in for_each_block)",
    "accumulation: the responses added to both discs of each pair in list order (ChuteForces::apply_block)",
    "per-disc pass: the integrator's update, wrap, gravity, guard reductions and displacement test in "
    "one loop (ChuteForces::begin_evaluation, inlined into the kernel's step loop)",
    "split method: conservative pass and pairwise relaxation",
    "observables (energies: extra neighbour pass for the elastic energy)",
    "output (HDF5 writing, compression)",
    "memory traffic: memset/memmove (start-up)",
    "start-up and other",
]


def classify(report):
    shares = dict.fromkeys(PHASES, 0.0)
    top = []
    for line in report.splitlines():
        m = re.match(r"\s+([0-9.]+)%\s+(\S+)\s+\[(.)\]\s+(.*)$", line)
        if not m:
            continue
        pct, dso, _, sym = float(m.group(1)), m.group(2), m.group(3), m.group(4).strip()
        name = strip_templates(sym)
        if "respond_block" in name or "respond_pairs" in name or "block_tally" in name \
                or "bed_pairs_before" in name or "for_each_block" in name:
            ph = PHASES[1]
        elif "apply_block" in name:
            ph = PHASES[2]
        elif "CellList" in name or "NeighbourList" in name or ("sort" in name and "CandidatePair" in sym) \
                or ("sort" in name and "CellList" in sym):
            ph = PHASES[0]
        elif "elastic_energy" in name or "Engine::energy" in name:
            ph = PHASES[5]
        elif name.startswith("chute::ChuteForces::conservative") or name.startswith("chute::ChuteForces::relax"):
            ph = PHASES[4]
        elif "ChuteForces::evaluate" in name or "begin_evaluation" in name \
                or "ChuteForces::operator()" in name or "__gen_vtable_impl" in name or "Kernel::advance" in name \
                or "Engine::advance" in name or "GearPredictorCorrector" in name or "VelocityVerlet" in name \
                or "verlet_kick" in name:
            ph = PHASES[3]
        elif "hdf5" in dso or "libz" in dso or "libsz" in dso or "RunWriter" in name or name.startswith("H5"):
            ph = PHASES[6]
        elif "memset" in name or "memmove" in name or "memcpy" in name:
            ph = PHASES[7]
        else:
            ph = PHASES[8]
        shares[ph] += pct
        if len(top) < 8:
            top.append((pct, name[:110]))
    return shares, top


def fmt(x):
    return f"{x:.3g}"


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def effects_section(b):
    a = b.a
    L = []
    L.append(f"## 5. What each effect costs (chute-sim, N = {a.effect_n}, velocity Verlet, dt = 5e-4 s, "
             f"{b.effect_steps} steps, median of {a.effect_reps} alternating repetitions)\n")
    L.append("| variant | particle-steps/s | vs frictional (median of the repetitions' ratios) | per repetition | "
             "output file |")
    L.append("|---|---|---|---|---|")
    frictional = b.effect_rows["frictional (Haff-Werner + rotation)"]
    for name, rs in b.effect_rows.items():
        v = median([r["pss"] for r in rs])
        # each repetition's run against the frictional run of the same repetition: the machine's
        # speed drifts over minutes, much less within one repetition
        ratios = [r["pss"] / f["pss"] for r, f in zip(rs, frictional)]
        size = rs[0].get("output_bytes")
        L.append(f"| {name} | {fmt(v)} | {median(ratios):.2f} | {', '.join(f'{x:.2f}' for x in ratios)} | "
                 f"{f'{size / 1e6:.1f} MB' if size else '-'} |")
    L.append("")
    return L


def history_section(b):
    a = b.a
    L = []
    if not getattr(b, "history_rows", None):
        return L
    n, steps = a.history_n, b.history_steps
    L.append(f"## 5c. Cundall-Strack vs LAMMPS tangential linear_history (N = {n}, velocity Verlet / nve/sphere, "
             f"dt = {DT_VERLET:g} s, {steps} steps, single thread, {a.reps} alternating repetition(s))\n")
    L.append("Same tiled start as section 1 (chute-sim's 0-step state of the run with effects.friction cundall_strack "
             f"-> make_data.py), LAMMPS skin {b.skin} m. Mapping: pair granular hertz k_N/sqrt(R_eff) gamma_N "
             f"damping mass_velocity tangential linear_history k_T x_t mu with k_T = {a.k_t:g} N/m, x_t = gamma_T / "
             "gamma_N = 0 (gamma_T = 0), mu = 0.5; both cap at mu |F_N incl. damping| and reset the stretch to the "
             "cap. Not mapped: the slip's lever arms (LAMMPS full radii, chute-sim r - xi/2).\n")
    L.append("| repetition | LAMMPS 1 rank p-steps/s | chute-sim p-steps/s | chute-sim / LAMMPS | target | met |")
    L.append("|---|---|---|---|---|---|")
    lam = [r for r in b.history_rows if r["code"] == "lammps"]
    cs = [r for r in b.history_rows if r["code"] == "chute-sim"]
    ratios = [c["pss"] / l["pss"] for c, l in zip(cs, lam)]
    for i, (c, l, q) in enumerate(zip(cs, lam, ratios)):
        L.append(f"| {i} | {fmt(l['pss'])} | {fmt(c['pss'])} | {q:.2f} | >= 3x | {'yes' if q >= 3 else 'NO'} |")
    if len(ratios) > 1:
        L.append(f"| median | {fmt(median([r['pss'] for r in lam]))} | {fmt(median([r['pss'] for r in cs]))} | "
                 f"{median(ratios):.2f} | >= 3x | {'yes' if median(ratios) >= 3 else 'NO'} |")
    ls, lk = b.history_ke["lammps"]
    cs_, ck = b.history_ke["chute"]
    common = np.intersect1d(ls, cs_)
    lk_, ck_ = lk[np.isin(ls, common)], ck[np.isin(cs_, common)]
    L.append(f"\nKinetic energy T + T_r (J, {len(common)} common samples, repetition 0): start {ck_[0]:.4g}; "
             f"mean LAMMPS {lk_.mean():.5g}, chute-sim {ck_.mean():.5g} "
             f"({(lk_.mean() - ck_.mean()) / ck_.mean() * 100:+.2f}%); end LAMMPS {lk_[-1]:.4g}, chute-sim "
             f"{ck_[-1]:.4g}; max |dev| {float(np.max(np.abs(lk_ - ck_) / ck_)) * 100:.2f}%.\n")
    return L


def later_sections(b):
    """Sections 8 and 9, when they ran."""
    L = []
    if getattr(b, "accuracy", None):
        L += b.accuracy.section()
    if getattr(b, "onset", None):
        L += ["## 9. Contact onset: restitution error against dt and the touch's phase (bench/onset_scan.py)\n",
              onset_scan.table(*b.onset), ""]
    return L


def threads_section(b):
    a = b.a
    limit = b.two_core_limit
    L = [f"## 5b. Threads (chute-sim --threads, N = {max(a.sizes)}, median of {a.reps} alternating repetitions)\n",
         "What two threads can give on this machine (bench/two_cores.cpp, built and run here, best of 7 at the "
         f"start): a compute-bound loop (square roots and divisions in registers) {limit['compute']:.2f}x, a "
         f"bandwidth-bound loop (a triad over 3 x 128 MiB) {limit['bandwidth']:.2f}x, a cache-bound loop "
         f"(gathers by index from 8 MiB) {limit['cache']:.2f}x. The probe runs again, once, before each "
         "repetition; the table gives the medians of those runs next to the step's.\n",
         "| integrator | 1 thread | 2 threads | speed-up | compute-bound probe | cache-bound probe | bandwidth probe "
         "| share of the compute-bound | share of the cache-bound | target (1.8x) |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for integ in ("velocity-verlet", "gear-3/16"):
        one = median([r["pss"] for r, _ in b.thread_rows.get((integ, 1), [])] or [float("nan")])
        two = median([r["pss"] for r, _ in b.thread_rows.get((integ, 2), [])] or [float("nan")])
        up = two / one
        probes = b.probe_rows.get(integ, [])
        probe = {k: median([p[k] for p in probes]) if probes else float("nan") for k in ("compute", "cache", "bandwidth")}
        L.append(f"| {integ} | {fmt(one)} | {fmt(two)} | {up:.2f} | {probe['compute']:.2f} | {probe['cache']:.2f} | "
                 f"{probe['bandwidth']:.2f} | {up / probe['compute'] * 100:.0f}% | {up / probe['cache'] * 100:.0f}% | "
                 f"{'yes' if up >= 1.8 else 'NO'} |")
    L.append("")
    L.append("Per repetition (1-thread and 2-thread particle-steps/s, the speed-up, the probes' speed-ups just before):\n")
    L.append("| integrator | repetition | 1 thread | 2 threads | speed-up | compute | cache | bandwidth |")
    L.append("|---|---|---|---|---|---|---|---|")
    for integ in ("velocity-verlet", "gear-3/16"):
        ones = [r["pss"] for r, _ in b.thread_rows.get((integ, 1), [])]
        twos = [r["pss"] for r, _ in b.thread_rows.get((integ, 2), [])]
        for rep, (o, t, p) in enumerate(zip(ones, twos, b.probe_rows.get(integ, []))):
            L.append(f"| {integ} | {rep + 1} | {fmt(o)} | {fmt(t)} | {t / o:.2f} | {p['compute']:.2f} | "
                     f"{p['cache']:.2f} | {p['bandwidth']:.2f} |")
    L.append("")
    return L


def write_partial_report(b, meta):
    """--only: the header and the sections that ran."""
    a = b.a
    L = ["# chute-sim benchmark (partial: --only " + ",".join(a.only) + ")\n",
         f"- date: {meta['date']}; command: `{meta['command']}`",
         f"- machine: {meta['machine']}",
         f"- chute-sim {meta['chute_version']} ({b.chute}); LAMMPS {meta['lammps_version']} ({b.lmp})",
         f"- load average at start / end: {meta['load_start']} / {os.getloadavg()}",
         f"- scene: configs/paper-smooth-20.yaml settled {a.settle} s, tiled to N = 400 K; repetitions: "
         f"{a.effect_reps} (effects), {a.reps} (history).\n"]
    if b.skin is not None:
        L.append("- LAMMPS skin tuned: " + ", ".join(f"{s_} m: {fmt(r)} p-steps/s ({nb} builds)"
                                                  for s_, r, nb in b.skin_table) + f" -> {b.skin} m\n")
    if "effects" in a.only:
        L += effects_section(b)
    if "history" in a.only:
        L += history_section(b)
    if "threads" in a.only:
        L += threads_section(b)
    L += later_sections(b)
    L += [f"- note: {note}" for note in b.notes]
    text = "\n".join(L) + "\n"
    with open(os.path.join(b.out, "report.md"), "w") as f:
        f.write(text)
    with open(os.path.join(b.out, "results.csv"), "w", newline="") as f:
        keys = ["group", "code", "variant", "ranks", "N", "dt", "steps", "loop_s", "wall_s", "cpu_s", "pss",
                "rss_bytes", "extra", "tag", "output_bytes"]
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in b.rows:
            w.writerow(r)
    return text


def write_report(b, meta):
    a = b.a
    rows = b.rows
    L = []
    L.append("# chute-sim vs LAMMPS: smooth-bed chute benchmark\n")
    L.append(f"- date: {meta['date']}; command: `{meta['command']}`")
    L.append(f"- machine: {meta['machine']}")
    L.append(f"- chute-sim {meta['chute_version']} ({b.chute}); LAMMPS {meta['lammps_version']} ({b.lmp}), MPI: "
             f"{'mpirun' if b.mpirun else 'none'}")
    L.append(f"- load average at start / end: {meta['load_start']} / {os.getloadavg()}")
    L.append("- scene: configs/paper-smooth-20.yaml (R = 10 m, smooth bed R_S = 0.66 R, 20 deg, k_N = 100, "
             "gamma_N = 1000, gamma_S = 300, mu = 0.5, M_eff = M/2 for every contact, attractive damping kept), "
             f"settled {a.settle} s with velocity Verlet from its lattice, then tiled along x to N = 400 K "
             "(L = K x 501.6 m, 38 K bed discs).")
    L.append(f"- every number below: the median of {a.reps} alternating repetitions unless said otherwise; "
             "particle-steps/s counts flowing discs only; timing = the codes' own loop timers (wall clock).")
    L.append(f"- LAMMPS neighbour settings: `neighbor {b.skin} bin`, `neigh_modify delay 0 every 1 check yes "
             "exclude group bed bed`; skin tuned at N = "
             f"{b.skin_n} ({b.skin_steps} steps, dt = 5e-4, best of {a.skin_reps}): " +
             ", ".join(f"{s} m: {fmt(r)} p-steps/s ({nb} builds)" for s, r, nb in b.skin_table) + ".\n")

    def med(**kw):
        sel = [r["pss"] for r in rows if all(r.get(k) == v for k, v in kw.items())]
        return median(sel), sel

    L.append("## 1. Throughput per N (particle-steps per second), single thread unless said\n")
    native = bool(b.lmp_native)
    L.append("| N | steps | dt / s | LAMMPS 1 rank | LAMMPS 2 ranks | " +
             ("native LAMMPS 1 rank | native LAMMPS 2 cores (best of 2 ranks, 2 threads) | " if native else "") +
             "chute-sim | chute-sim integrator | chute-sim / LAMMPS-1 | chute-sim / LAMMPS-2 | " +
             ("chute-sim / native-1 | chute-sim / native-2 | " if native else "") + "target | met |")
    L.append("|---|---|---|---|---|" + ("---|---|---|---|" if native else "") + "---|---|---|---|---|---|")
    csv_ratio = []
    b.native_ratios = {}
    for n in a.sizes:
        for dt, integ, target in ((DT_VERLET, "velocity-verlet", 4.0), (DT_GEAR, "gear-3/16", 3.0)):
            l1, l1s = med(group="compare", N=n, dt=dt, code="lammps", ranks=1)
            l2, _ = med(group="compare", N=n, dt=dt, code="lammps", ranks=2)
            c, cs = med(group="compare", N=n, dt=dt, code="chute-sim")
            steps = next(r["steps"] for r in rows if r.get("group") == "compare" and r["N"] == n and r["dt"] == dt
                         and r["ranks"] == 1 and r["code"] == "lammps")
            # ratio: median of the per-repetition ratios (runs adjacent in time)
            pr = [x / y for x, y in zip(cs, l1s)]
            ratio = median(pr)
            met = ratio >= target
            native_cells = ""
            if native:
                n1, n1s = med(group="compare", N=n, dt=dt, code="lammps-native", ranks=1, threads=1)
                n2r, _ = med(group="compare", N=n, dt=dt, code="lammps-native", ranks=2, threads=1)
                n2t, _ = med(group="compare", N=n, dt=dt, code="lammps-native", ranks=1, threads=2)
                n2, how = (n2r, "ranks") if not n2t > n2r else (n2t, "threads")
                npr = [x / y for x, y in zip(cs, n1s)]
                nratio = median(npr)
                b.native_ratios[(n, integ)] = (nratio, target, n1, n2, how, l1)
                met = met and nratio >= target
                native_cells = (f"{fmt(n1)} | {fmt(n2)} (2 {how}; ranks {fmt(n2r)}, threads {fmt(n2t)}) | ")
            L.append(f"| {n} | {steps} | {dt:g} | {fmt(l1)} | {fmt(l2)} | {native_cells}{fmt(c)} | {integ} | {ratio:.2f} "
                     f"(per rep: {', '.join(f'{x:.2f}' for x in pr)}) | {c / l2:.2f} | " +
                     (f"{nratio:.2f} (per rep: {', '.join(f'{x:.2f}' for x in npr)}) | {c / n2:.2f} | " if native else "") +
                     f">= {target:g}x | {'yes' if met else 'NO'} |")
            csv_ratio.append((n, dt, integ, l1, l2, c, ratio))
    if native:
        L.append("\nnative LAMMPS: " + b.native_description + ". Same deck, start, skin and steps as Debian's "
                 "binary; its native / packaged speed at 1 rank: " + ", ".join(
                     f"N = {n} {i}: {v[2] / v[5]:.2f}" for (n, i), v in b.native_ratios.items()) + ".")
    L.append("\nLAMMPS 2-rank runs: `mpirun -np 2 --mca mpi_yield_when_idle 1`, a quarter of the steps from the "
             "same start; on this shared machine they are the noisiest numbers here.")
    L.append("\nLAMMPS time by section (its own timer, 1 rank, rep 0): " + "; ".join(
        f"N={r['N']} dt={r['dt']:g}: {r['phases']}, {r['neigh_builds']} neighbour builds"
        for r in rows if r.get("group") == "compare" and r["code"] == "lammps" and r["ranks"] == 1
        and r["tag"].endswith("-r0")) + ".\n")

    L.append("## 2. Energy check: do both runs stay in the same physical state?\n")
    L.append("Kinetic energy T + T_r (J) sampled every steps/20 steps in both codes from the identical start "
             "(LAMMPS rotational energy from erotate/sphere x 1.25 for the disc inertia), averaged over the run. "
             f"'seed scatter': standard deviation of the run mean over chute-sim runs of the same length from "
             f"the scene settled from lattices with seeds 1..{a.replicas + 1} (N = 400). 'max dev.': largest "
             "|KE_LAMMPS(t) - KE_chute(t)| / KE_chute(t) over the samples. Agreement: |difference| <= 2 seed "
             "scatters (for N > 400 the N = 400 relative scatter, an upper bound since the tiles start as "
             "copies).\n")
    L.append("| N | dt / s | KE start | LAMMPS mean | chute-sim mean | difference | max dev. | "
             "seed means (N=400) | seed scatter | LAMMPS KE end | chute-sim KE end | verdict |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in a.sizes:
        for dt in (DT_VERLET, DT_GEAR):
            ls, lk = b.energy_files[(n, dt, "lammps")]
            cs_, ck = b.energy_files[(n, dt, "chute")]
            common = np.intersect1d(ls, cs_)
            lk_ = lk[np.isin(ls, common)]
            ck_ = ck[np.isin(cs_, common)]
            diff = (lk_.mean() - ck_.mean()) / ck_.mean()
            maxdev = float(np.max(np.abs(lk_ - ck_) / ck_))
            if n == min(a.sizes):
                reps = b.replicas[dt] + [float(ck_.mean())]
                sd = statistics.stdev(reps) if len(reps) > 1 else float("nan")
                verdict = "agree" if abs(lk_.mean() - ck_.mean()) <= 2 * sd else "DIFFER (> 2 sd)"
                rtxt, stxt = ", ".join(f"{x:.4g}" for x in b.replicas[dt]), f"{sd:.3g} ({sd / ck_.mean() * 100:.2f}%)"
                rel_sd = sd / ck_.mean()
            else:
                # the tiles start as copies of the N = 400 state, so the N = 400 replica scatter
                # (relative) bounds the scatter of the longer chutes' run means from above
                verdict = "agree" if abs(diff) <= 2 * rel_sd else "DIFFER (> 2 sd of N=400)"
                rtxt, stxt = "-", f"<= {rel_sd * 100:.2f}% (N=400's)"
            L.append(f"| {n} | {dt:g} | {ck_[0]:.4g} | {lk_.mean():.5g} | {ck_.mean():.5g} | {diff * 100:+.2f}% | "
                     f"{maxdev * 100:.2f}% | "
                     f"{rtxt} | {stxt} | {lk_[-1]:.4g} | {ck_[-1]:.4g} | {verdict} |")
    L.append("")

    L.append("## 3. chute-sim cost per particle-step vs N (single thread)\n")
    L.append("| N | integrator | dt / s | steps | particle-steps/s | ns per particle-step | vs N = 4000 |")
    L.append("|---|---|---|---|---|---|---|")
    flat = {}
    for integ, dt in (("velocity-verlet", DT_VERLET), ("gear-3/16", DT_GEAR)):
        ref, _ = med(group="compare", N=4000, dt=dt, code="chute-sim")
        for n in list(a.sizes) + [a.big_n]:
            grp = "big" if n == a.big_n else "compare"
            v, vs = med(group=grp, N=n, dt=dt, code="chute-sim")
            steps = next((r["steps"] for r in rows if r.get("group") == grp and r["N"] == n and r["dt"] == dt
                          and r["code"] == "chute-sim"), 0)
            if n == a.big_n:
                _, refs = med(group="flat-ref", dt=dt, code="chute-sim")
                pr = [x / y for x, y in zip(refs, vs)]
                flat[integ] = median(pr)
                vs_txt = (f"{flat[integ]:.2f}x (median of {len(pr)} pairs with an N = 4000 run of as many "
                          f"particle-steps just before: "
                          f"{', '.join(f'{x:.2f}' for x in pr)})")
            else:
                vs_txt = f"{ref / v:.2f}x"
            L.append(f"| {n} | {integ} | {dt:g} | {steps} | {fmt(v)} | {1e9 / v:.0f} | {vs_txt} |")
    L.append("\nTarget: cost flat within 1.5x from N = 4000 to N = 10^6, as the median of the paired ratios: " +
             "; ".join(f"{k}: {v:.2f}x ({'met' if v <= 1.5 else 'NOT met'})" for k, v in flat.items()) + ".\n")

    L.append("## 4. Peak memory at N = 10^6 (VmHWM of the chute-sim process, polled every 20 ms)\n")
    L.append("| integrator | peak RSS (VmHWM) / MB | bytes per disc | target < 300 B | same binary at N = 400 / MB |")
    L.append("|---|---|---|---|---|")
    for integ in ("velocity-verlet", "gear-3/16"):
        rs = [r["rss_bytes"] for r in rows if r.get("group") == "big" and r["variant"] == integ]
        rss = max(rs)
        per = rss / a.big_n
        L.append(f"| {integ} | {rss / 1e6:.0f} | {per:.0f} | {'met' if per < 300 else 'NOT met'} | "
                 f"{b.rss_baseline / 1e6:.1f} |")
    L.append(f"\n(the 10^6 runs: {a.big_steps} steps from the tiled start, no energies, no trajectories; the "
             "peak includes reading the start file.)\n")
    if getattr(b, "resume_rows", None):
        L.append("Resuming at N = 10^6 (no target): a run of the same scene with a checkpoint every 50 steps, "
                 f"stopped by SIGTERM after {a.resume_stop_after:g} s, then `chute-sim run --resume` to its end "
                 "(400 steps).\n")
        L.append("| integrator | stopped run: peak RSS / B per disc | resumed run: exit code | resumed run: peak RSS / "
                 "B per disc |")
        L.append("|---|---|---|---|")
        for r in b.resume_rows:
            if r["rss_resume"] is None:
                L.append(f"| {r['variant']} | {r['rss_stopped'] / a.big_n:.0f} | - (the run exited {r['stopped_rc']}, "
                         "not 5) | - |")
            else:
                L.append(f"| {r['variant']} | {r['rss_stopped'] / a.big_n:.0f} | {r['resume_rc']} | "
                         f"{r['rss_resume'] / a.big_n:.0f} |")
        L.append("")

    L += effects_section(b)
    L += history_section(b)
    L += threads_section(b)

    L.append("## 6. Where chute-sim's time goes (perf, self time by symbol, grouped)\n")
    if b.profiles:
        keys = list(b.profiles)
        L.append("| phase | " + " | ".join(f"N = {n}, {i} ({b.profiles[(n, i)][1]} steps)" for n, i in keys) + " |")
        L.append("|---|" + "---|" * len(keys))
        for ph in PHASES:
            L.append(f"| {ph} | " + " | ".join(f"{b.profiles[k][0][0][ph]:.1f}%" for k in keys) + " |")
        for k in keys:
            L.append(f"\nTop symbols, N = {k[0]}, {k[1]}: " + "; ".join(f"{p:.1f}% {s}" for p, s in b.profiles[k][0][1]))
        L.append("\nThe grouping is by symbol. The integrator's update and the guards run in one loop inlined "
                 "into the kernel's step loop (the std::variant visit, or GearPredictorCorrector::run), so perf "
                 "cannot split them further; the pair responses and the accumulation are functions of their "
                 "own.\n")
    else:
        L.append("no profile: " + "; ".join(b.notes) + "\n")
    L += later_sections(b)
    for note in b.notes:
        L.append(f"- note: {note}")
    text = "\n".join(L) + "\n"
    with open(os.path.join(b.out, "report.md"), "w") as f:
        f.write(text)
    with open(os.path.join(b.out, "results.csv"), "w", newline="") as f:
        keys = ["group", "code", "variant", "ranks", "N", "dt", "steps", "loop_s", "wall_s", "cpu_s", "pss",
                "rss_bytes", "energy_interval", "trajectory_interval", "extra", "neigh_builds", "phases", "tag",
                "output_bytes"]
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return text


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small workloads, one repetition (under a minute)")
    ap.add_argument("--out", default="/tmp/chute-bench")
    ap.add_argument("--chute-sim", default=os.environ.get("CHUTE_BIN") or os.path.join(ROOT, "build", "chute-sim"),
                    help="the chute-sim binary (default: $CHUTE_BIN, else build/chute-sim)")
    ap.add_argument("--lmp", default=shutil.which("lmp") or "lmp")
    ap.add_argument("--lmp-native", default=os.environ.get("LMP_NATIVE", ""),
                    help="a LAMMPS built for this machine (bench/lammps/build_native.sh prints its path; "
                         "default: $LMP_NATIVE; none: the native columns are left out)")
    ap.add_argument("--only", default="", help="comma-separated parts to run alone: effects (section 5), history "
                    "(5c: Cundall-Strack vs LAMMPS linear_history), threads (5b), accuracy (8: the cost of a given "
                    "accuracy against LAMMPS), onset (9: the contact-onset scan); default: everything")
    ap.add_argument("--figures", default="", help="where the plots go (default: --out); scripts/benchmark.sh "
                    "gives docs/figures/benchmark")
    ap.add_argument("--k-t", type=float, default=20.0, help="contact.k_T / N/m of the Cundall-Strack runs (20)")
    ap.add_argument("--mu-r", type=float, default=0.1, help="contact.mu_R of the rolling-resistance runs (0.1)")
    a = ap.parse_args()
    a.only = [x for x in a.only.split(",") if x]
    if set(a.only) - {"effects", "history", "accuracy", "onset", "threads"}:
        ap.error("--only takes effects, history, accuracy, onset and/or threads")
    a.history_n = 4000
    a.settle = 10.0
    a.sizes = [400, 4000, 40000]
    a.max_lammps_n = 40000
    a.big_n = 1000000
    a.effect_n = 4000
    a.skins = [0.5, 1.0, 2.0, 4.0]
    if a.quick:
        a.work, a.reps, a.replicas, a.skin_reps = 3e6, 1, 2, 1
        a.effect_reps = 1
        a.big_steps, a.big_reps = 3, 1
        a.resume_memory, a.resume_stop_after = False, 0
        a.skins = [1.0, 2.0]
        a.profile_runs = [(4000, "velocity-verlet", DT_VERLET, 1000)]
    else:
        # 5 repetitions: the machine's speed changes by up to 1.4x for seconds to minutes, and with
        # 3 one slow run could set the median (docs/reports/performance.md)
        a.work, a.reps, a.replicas, a.skin_reps = 3e7, 5, 3, 2
        a.effect_reps = 5
        a.big_steps, a.big_reps = 200, 5  # enough that the first neighbour build is a small part
        a.resume_memory, a.resume_stop_after = True, 8.0
        a.profile_runs = [(4000, "velocity-verlet", DT_VERLET, 10000), (4000, "gear-3/16", DT_GEAR, 10000),
                          (1000000, "velocity-verlet", DT_VERLET, 100)]
    a.profile_energy_interval = 0
    t0 = time.time()
    meta = dict(date=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                command=" ".join(["scripts/benchmark.sh"] + sys.argv[1:]),
                machine=f"{platform.node()}, {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
                        f"{cpu_model()}, shared with other jobs (see load average)",
                chute_version=subprocess.run([a.chute_sim, "--version"], capture_output=True, text=True).stdout.strip(),
                lammps_version=lammps_version(a.lmp), load_start=os.getloadavg())
    for d in ("runs", "starts"):
        os.makedirs(os.path.join(a.out, d), exist_ok=True)
    b = Bench(a)
    b.native_description = native_description(a.lmp_native) if a.lmp_native else ""
    settle_h5 = b.settle()
    figures = a.figures or a.out
    if a.only:
        nbed, length = b.make_start(settle_h5, 4000)
        log(f"start N=4000: {nbed} bed discs, L = {length:.6g} m")
        if "threads" in a.only:
            nbed, length = b.make_start(settle_h5, max(a.sizes))
            log("threads ...")
            b.threads()
        if "accuracy" in a.only:
            b.tune_skin()
            log("the cost of a given accuracy ...")
            b.accuracy = AccuracyCost(b, a.quick)
            b.accuracy.run()
            b.accuracy.figure(os.path.join(figures, "accuracy-cost.png"))
        if "onset" in a.only:
            log("contact-onset scan ...")
            b.onset = onset_scan.scan(a.chute_sim, a.out, a.quick)
            onset_scan.figure(*b.onset, os.path.join(figures, "onset-scan.png"))
        if "history" in a.only:
            b.tune_skin()
            log("Cundall-Strack vs LAMMPS linear_history ...")
            b.history_compare()
        if "effects" in a.only:
            log("per-effect costs ...")
            b.effects()
        text = write_partial_report(b, meta)
        print(text)
        log(f"benchmark done in {time.time() - t0:.0f} s; report: {os.path.join(a.out, 'report.md')}")
        return
    for n in a.sizes + [a.big_n]:
        nbed, length = b.make_start(settle_h5, n)
        log(f"start N={n}: {nbed} bed discs, L = {length:.6g} m")
    b.tune_skin()
    log("comparison runs ...")
    b.compare()
    log("chute-sim alone at N = 10^6 ...")
    b.chute_alone()
    log("per-effect costs ...")
    b.effects()
    log("Cundall-Strack vs LAMMPS linear_history ...")
    b.history_compare()
    log("threads ...")
    b.threads()
    log("profile ...")
    b.profile()
    log("the cost of a given accuracy ...")
    b.accuracy = AccuracyCost(b, a.quick)
    b.accuracy.run()
    b.accuracy.figure(os.path.join(figures, "accuracy-cost.png"))
    log("contact-onset scan ...")
    b.onset = onset_scan.scan(a.chute_sim, a.out, a.quick)
    onset_scan.figure(*b.onset, os.path.join(figures, "onset-scan.png"))
    text = write_report(b, meta)
    print(text)
    log(f"benchmark done in {time.time() - t0:.0f} s; report: {os.path.join(a.out, 'report.md')}")


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def native_description(lmp):
    """How the native LAMMPS was built, from its CMake cache beside it (bench/lammps/build_native.sh)."""
    cache = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(lmp))), "build", "CMakeCache.txt")
    flags = ""
    if os.path.exists(cache):
        for line in open(cache):
            if line.startswith("CMAKE_CXX_FLAGS_RELEASE:"):
                flags = line.split("=", 1)[1].strip()
    out = subprocess.run([lmp, "-h"], capture_output=True, text=True).stdout
    packages = re.search(r"Installed packages:\s*\n\s*\n?(.*?)\n\s*\n", out, re.S)
    return (f"{lmp} ({lammps_version(lmp)}), built from Debian's source package with CMake, CXX flags `{flags}`, "
            f"packages {packages.group(1).split() if packages else '?'}, MPI and OpenMP")


def lammps_version(lmp):
    try:
        out = subprocess.run([lmp, "-h"], capture_output=True, text=True, timeout=30).stdout
        m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.*)", out)
        return m.group(1).strip() if m else "unknown"
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"


if __name__ == "__main__":
    main()
