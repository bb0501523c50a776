"""The cost of a given accuracy: chute-sim against LAMMPS at equal accuracy (section 8 of the
benchmark, bench/run_bench.py; `--only accuracy` runs it alone).

For each scene (the paper's smooth-bed chute, and a bouncing material: the linear law with
e = 0.85 and t_c = 0.05 s on the same chute) and each code:
  1. starts: the scene settled from its lattice with seeds 1..S (velocity Verlet, dt = 5e-4 s),
     tiled to N discs (bench/make_start.py); LAMMPS reads chute-sim's own initial state;
  2. runs of T seconds from each start at a ladder of dt per method, the kinetic energy T + T_r
     sampled every 0.01 s; the reference of each code is its own run at a small dt from the same
     start (chute-sim: velocity Verlet with integration.contact_onset resolved; LAMMPS: velocity
     Verlet), so that the KE error of a run is its mean KE over the reference's, paired by seed;
  3. a head-on pair with the scene's constants at 1 m/s, the touch at 4 phases inside a step:
     the largest |e(dt) - e| against the law's own e (closed form for the linear law; the paper's
     constants glue the pair, e = 0, in both codes);
  4. the accuracy: |mean over seeds of the paired KE error| <= 2 % and the restitution error
     <= 1e-3. The cost: wall seconds per simulated second (each code's loop timer / T, median
     over the seeds). chute-sim's cheapest run that is accurate, against LAMMPS's largest
     accurate dt (packaged and native builds), one thread each, then on 2 cores (chute-sim
     --threads 2; LAMMPS 2 MPI ranks or 2 OpenMP threads, the faster).
"""
import json
import math
import os
import re
import statistics
import subprocess

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER_SCENE = os.path.join(ROOT, "configs", "paper-smooth-20.yaml")
PAIR_SCENE = os.path.join(ROOT, "configs", "two-disc-collision.yaml")
MAKE_START = os.path.join(ROOT, "bench", "make_start.py")
MAKE_DATA = os.path.join(ROOT, "bench", "lammps", "make_data.py")
PY = "/usr/bin/python3"
KE_TOLERANCE = 0.02
RESTITUTION_TOLERANCE = 1e-3
SAMPLE_EVERY = 0.01  # s of simulated time between kinetic-energy samples


def bouncy_constants(e=0.85, t_c=0.05, m_eff=0.5):
    """k_N, gamma_N of the unclamped linear law with restitution e and contact time t_c for M_eff."""
    beta = -math.log(e) / t_c
    return m_eff * ((math.pi / t_c) ** 2 + beta ** 2), 2.0 * beta


K_BOUNCY, G_BOUNCY = bouncy_constants()
SCENES = {
    "paper": dict(title="the paper's smooth-bed chute (Hertz k_N = 100, gamma_N = 1000: e = 0)", sets=[],
                  short="the paper's smooth-bed chute (e = 0)",
                  restitution=0.0),
    "bouncy": dict(title=f"a bouncing material on the same chute (linear law, e = 0.85, t_c = 0.05 s: "
                         f"k_N = {K_BOUNCY:.6g} N/m, gamma_N = {G_BOUNCY:.6g} 1/s)",
                   sets=["contact.normal_law=linear", f"contact.k_N={K_BOUNCY!r}", f"contact.gamma_N={G_BOUNCY!r}"],
                   short="a bouncing material (linear law, e = 0.85, t_c = 0.05 s)",
                   restitution=0.85),
}
# (method, contact_onset): the dt ladder per scene; the reference last.
LADDERS = {
    "paper": {("velocity-verlet", "sampled"): [1e-4, 2e-4, 5e-4],
              ("velocity-verlet", "resolved"): [1e-4, 2e-4, 3.5e-4],  # resolved's limit: 3.7e-4 s here
              ("gear-3/16", "sampled"): [2.5e-5, 5e-5],
              ("gear-3/16", "resolved"): [2.5e-5, 5e-5],
              ("verlet-exact-damping", "sampled"): [5e-4, 1e-3, 2e-3, 4e-3, 8e-3],
              ("lammps", ""): [5e-5, 1e-4, 2e-4, 5e-4]},
    "bouncy": {("velocity-verlet", "sampled"): [2.5e-4, 5e-4, 1e-3, 1.5e-3, 2e-3],
               ("velocity-verlet", "resolved"): [5e-4, 1e-3, 1.5e-3, 2e-3],
               ("gear-3/16", "sampled"): [2.5e-4, 5e-4],
               ("gear-3/16", "resolved"): [2.5e-4, 5e-4],
               ("verlet-exact-damping", "sampled"): [1e-3, 2e-3, 4e-3, 8e-3],
               ("lammps", ""): [2.5e-4, 5e-4, 1e-3, 1.5e-3, 2e-3]},
}
REFERENCE_DT = {"paper": 2.5e-5, "bouncy": 1e-4}


def log(msg):
    print(msg, file=__import__("sys").stderr, flush=True)


class AccuracyCost:
    def __init__(self, bench, quick):
        self.b = bench
        self.quick = quick
        self.n = 400 if quick else 4000
        self.seeds = [1] if quick else [1, 2, 3]
        self.span = 0.2 if quick else 2.0  # simulated seconds per run
        self.settle_s = 2.0 if quick else 10.0
        self.dir = os.path.join(bench.out, "accuracy")
        os.makedirs(self.dir, exist_ok=True)
        self.results = {}  # scene -> list of dicts

    # ------------------------------------------------------------------ runs
    def chute(self, cmd_tail, tag):
        logf = os.path.join(self.dir, f"{tag}.log")
        from run_bench import run_child
        rc, wall, _, _ = run_child([self.b.chute] + cmd_tail, logf)
        text = open(logf).read()
        if rc != 0:
            return None
        m = re.search(r"completed: (\d+) steps in ([0-9.]+) s \(([0-9.]+) steps/s", text)
        return int(m.group(1)) / float(m.group(3)) if m and float(m.group(3)) > 0 else math.nan  # -q: no timing

    def settle_and_tile(self, scene, seed):
        out = os.path.join(self.dir, f"settle-{scene}-{seed}.h5")
        steps = int(round(self.settle_s / 5e-4))
        cmd = ["run", PAPER_SCENE, "-q", "--overwrite", "-o", out, "--set", f"seed={seed}",
               "--set", "integration.integrator=velocity-verlet", "--set", "integration.dt=0.0005",
               "--set", f"integration.steps={steps}", "--set", f"output.trajectory_interval={steps}",
               "--set", "output.energy_interval=0"]
        for s in SCENES[scene]["sets"]:
            cmd += ["--set", s]
        if self.chute(cmd, f"settle-{scene}-{seed}") is None:
            raise SystemExit(f"accuracy: settling {scene} seed {seed} failed (see {self.dir})")
        start = os.path.join(self.dir, f"start-{scene}-{seed}.h5")
        res = subprocess.run([PY, MAKE_START, out, str(self.n // 400), start], check=True, capture_output=True, text=True)
        length_r = float(res.stdout.split()[1])
        init = os.path.join(self.dir, f"init-{scene}-{seed}.h5")
        cmd = self.run_args(scene, start, length_r, "velocity-verlet", "sampled", 5e-4, 0, init)
        cmd[cmd.index("output.trajectory_interval=0")] = "output.trajectory_interval=1"
        self.chute(cmd, f"init-{scene}-{seed}")
        data, pair = os.path.join(self.dir, f"data-{scene}-{seed}.lmp"), os.path.join(self.dir, f"pair-{scene}-{seed}.in")
        subprocess.run([PY, MAKE_DATA, init, data, pair], check=True, capture_output=True)
        return start, length_r, (data, pair)

    def run_args(self, scene, start, length_r, integrator, onset, dt, steps, out, energy_every=0, threads=1):
        cmd = ["run", PAPER_SCENE, "--overwrite", "-o", out, "--threads", str(threads),
               "--set", "initial.kind=file", "--set", f"initial.file={start}", "--set", f"chute.length_R={length_r!r}",
               "--set", f"integration.integrator={integrator}", "--set", f"integration.dt={dt!r}",
               "--set", f"integration.steps={steps}", "--set", f"integration.contact_onset={onset}",
               "--set", f"output.energy_interval={energy_every}", "--set", "output.trajectory_interval=0",
               "--set", f"output.flush_interval={max(steps, 1)}"]
        for s in SCENES[scene]["sets"]:
            cmd += ["--set", s]
        return cmd

    def chute_ke_run(self, scene, start, length_r, integrator, onset, dt, tag, threads=1):
        steps = int(round(self.span / dt))
        every = max(1, int(round(SAMPLE_EVERY / dt)))
        out = os.path.join(self.dir, f"{tag}.h5")
        loop = self.chute(self.run_args(scene, start, length_r, integrator, onset, dt, steps, out, every, threads), tag)
        if loop is None:  # a guard stopped it: not accurate at any cost
            return None, None
        with h5py.File(out, "r") as f:
            e = f["observables/energy"]
            ke = e["kinetic_translational/value"][:] + e["kinetic_rotational/value"][:]
        os.remove(out)
        return float(np.mean(ke)), loop

    def lammps_ke_run(self, inputs, dt, tag, binary=None, ranks=1, threads=1):
        steps = int(round(self.span / dt))
        every = max(1, int(round(SAMPLE_EVERY / dt)))
        try:
            row, logf = self.b.run_lammps(self.n, dt, steps, ranks, tag, thermo=every, inputs=inputs, binary=binary,
                                          threads=threads)
        except SystemExit:
            return None, None
        _, ke = self.b.lammps_ke(logf)
        return float(np.mean(ke)) if len(ke) else None, row["loop_s"]

    # ------------------------------------------------------------------ restitution
    def pair_restitution_chute(self, scene, integrator, onset, dt):
        worst = 0.0
        for phase in (0.125, 0.375, 0.625, 0.875):
            e = self.pair_run(scene, integrator, onset, dt, phase)
            worst = max(worst, abs(e - SCENES[scene]["restitution"]) if e is not None else math.inf)
        return worst

    def pair_files(self, scene, dt, phase):
        gap = (3.0 + phase) * dt
        csv_path = os.path.join(self.dir, f"pair-{scene}.csv")
        with open(csv_path, "w") as f:
            f.write("x,y,vx,vy,omega,radius,mass\n")
            f.write(f"100.0,50.0,0.5,0,0,10.0,1.0\n{120.0 + gap!r},50.0,-0.5,0,0,10.0,1.0\n")
        duration = gap + (2.0 if scene == "paper" else 3.0 * 0.05)  # the paper's pair never parts
        return csv_path, int(math.ceil(duration / dt))

    def pair_run(self, scene, integrator, onset, dt, phase):
        csv_path, steps = self.pair_files(scene, dt, phase)
        out = os.path.join(self.dir, f"pair-{scene}.h5")
        cmd = ["run", PAIR_SCENE, "--overwrite", "-q", "-o", out, "--set", f"initial.file={csv_path}",
               "--set", f"integration.integrator={integrator}", "--set", f"integration.dt={dt!r}",
               "--set", f"integration.steps={steps}", "--set", f"integration.contact_onset={onset}",
               "--set", "output.energy_interval=0", "--set", f"output.trajectory_interval={steps}"]
        for s in SCENES[scene]["sets"]:
            cmd += ["--set", s]
        if self.chute(cmd, f"pair-{scene}") is None:
            return None
        with h5py.File(out, "r") as f:
            v = f["particles/flow/velocity/value"][-1]
        return max(0.0, (v[1, 0] - v[0, 0]) / 1.0)

    def pair_restitution_lammps(self, scene, dt, binary=None):
        worst = 0.0
        for phase in (0.125, 0.375, 0.625, 0.875):
            csv_path, steps = self.pair_files(scene, dt, phase)
            init = os.path.join(self.dir, f"pair-init-{scene}.h5")
            cmd = ["run", PAIR_SCENE, "--overwrite", "-q", "-o", init, "--set", f"initial.file={csv_path}",
                   "--set", "integration.integrator=velocity-verlet", "--set", f"integration.dt={dt!r}",
                   "--set", "integration.steps=0", "--set", "output.energy_interval=0",
                   "--set", "output.trajectory_interval=1",
                   # make_data.py maps the viscous friction; a head-on pair has no slip, so it does nothing
                   "--set", "effects.friction=haff_werner", "--set", "contact.gamma_S=300", "--set", "contact.mu=0.5"]
            for s in SCENES[scene]["sets"]:
                cmd += ["--set", s]
            self.chute(cmd, f"pair-init-{scene}")
            data, pair = os.path.join(self.dir, f"pair-{scene}.lmp"), os.path.join(self.dir, f"pair-{scene}.in")
            subprocess.run([PY, MAKE_DATA, init, data, pair], check=True, capture_output=True)
            try:
                _, logf = self.b.run_lammps(2, dt, steps, 1, f"pair-{scene}", thermo=steps, inputs=(data, pair),
                                            binary=binary, angle=0, gravity=0)
            except SystemExit:
                worst = math.inf
                continue
            _, ke = self.b.lammps_ke(logf)
            e = math.sqrt(max(ke[-1], 0.0) / ke[0]) if len(ke) >= 2 and ke[0] > 0 else math.inf
            worst = max(worst, abs(e - SCENES[scene]["restitution"]))
        return worst

    # ------------------------------------------------------------------ the comparison
    def run(self):
        for scene in SCENES:
            log(f"accuracy: {scene} ...")
            starts = {seed: self.settle_and_tile(scene, seed) for seed in self.seeds}
            ladders = {k: (v[-2:] if self.quick else v) for k, v in LADDERS[scene].items()}
            ref_dt = REFERENCE_DT[scene] * (4 if self.quick else 1)
            refs = {}
            for seed, (start, length_r, inputs) in starts.items():
                refs[("chute", seed)] = self.chute_ke_run(scene, start, length_r, "velocity-verlet", "resolved", ref_dt,
                                                          f"ref-chute-{scene}-{seed}")[0]
                refs[("lammps", seed)] = self.lammps_ke_run(inputs, ref_dt, f"ref-lammps-{scene}-{seed}")[0]
            rows = []
            for (method, onset), dts in ladders.items():
                for dt in dts:
                    errs, costs = [], []
                    for seed, (start, length_r, inputs) in starts.items():
                        tag = f"{scene}-{method.replace('/', '')}-{onset}-{dt:g}-{seed}"
                        if method == "lammps":
                            ke, loop = self.lammps_ke_run(inputs, dt, tag)
                            ref = refs[("lammps", seed)]
                        else:
                            ke, loop = self.chute_ke_run(scene, start, length_r, method, onset, dt, tag)
                            ref = refs[("chute", seed)]
                        errs.append(ke / ref - 1.0 if ke is not None and ref else math.inf)
                        costs.append(loop / self.span if loop is not None else math.inf)
                    if method == "lammps":
                        restitution = self.pair_restitution_lammps(scene, dt)
                    else:
                        restitution = self.pair_restitution_chute(scene, method, onset, dt)
                    ke_err = float(np.mean(errs)) if all(math.isfinite(x) for x in errs) else math.inf
                    rows.append(dict(scene=scene, method=method, onset=onset, dt=dt, ke_error=ke_err,
                                     ke_errors=[float(x) for x in errs], restitution_error=float(restitution),
                                     cost=float(statistics.median(costs)),
                                     accurate=bool(abs(ke_err) <= KE_TOLERANCE and restitution <= RESTITUTION_TOLERANCE)))
                    log(f"  {scene} {method} {onset} dt={dt:g}: KE err {ke_err * 100:+.2f}% "
                        f"(per seed {', '.join(f'{x * 100:+.2f}' for x in errs)}), restitution err {restitution:.1e}, "
                        f"{statistics.median(costs):.3g} wall s per simulated s")
            self.results[scene] = rows
            self.two_core_and_native(scene, starts, rows)
        with open(os.path.join(self.dir, "accuracy.json"), "w") as f:  # every row, for plots made later
            json.dump({k: v for k, v in self.results.items() if ":" not in k}, f, indent=1,
                      default=lambda v: v.item() if hasattr(v, "item") else str(v))  # numpy scalars

    def two_core_and_native(self, scene, starts, rows):
        """The winners' costs on 2 cores, and LAMMPS's winner dt with the native build."""
        win_chute = min((r for r in rows if r["method"] != "lammps" and r["accurate"]), key=lambda r: r["cost"],
                        default=None)
        win_lammps = max((r for r in rows if r["method"] == "lammps" and r["accurate"]), key=lambda r: r["dt"],
                         default=None)
        extra = {}
        seed = self.seeds[0]
        start, length_r, inputs = starts[seed]
        if win_chute:
            _, loop = self.chute_ke_run(scene, start, length_r, win_chute["method"], win_chute["onset"], win_chute["dt"],
                                        f"{scene}-winner-2threads", threads=2)
            _, loop1 = self.chute_ke_run(scene, start, length_r, win_chute["method"], win_chute["onset"],
                                         win_chute["dt"], f"{scene}-winner-1thread")
            extra["chute_2"] = loop / self.span if loop else math.inf
            extra["chute_1_same_seed"] = loop1 / self.span if loop1 else math.inf
        if win_lammps:
            dt = win_lammps["dt"]
            _, l1 = self.lammps_ke_run(inputs, dt, f"{scene}-lammps-winner-1")
            extra["lammps_1_same_seed"] = l1 / self.span if l1 else math.inf
            if self.b.mpirun:
                _, l2 = self.lammps_ke_run(inputs, dt, f"{scene}-lammps-winner-2", ranks=2)
                extra["lammps_2"] = l2 / self.span if l2 else math.inf
            if self.b.lmp_native:
                _, n1 = self.lammps_ke_run(inputs, dt, f"{scene}-native-winner-1", binary=self.b.lmp_native)
                _, n2r = self.lammps_ke_run(inputs, dt, f"{scene}-native-winner-2r", binary=self.b.lmp_native, ranks=2)
                _, n2t = self.lammps_ke_run(inputs, dt, f"{scene}-native-winner-2t", binary=self.b.lmp_native, threads=2)
                extra["native_1"] = n1 / self.span if n1 else math.inf
                extra["native_2"] = min(x / self.span for x in (n2r, n2t) if x) if (n2r or n2t) else math.inf
                extra["native_2_how"] = "2 ranks" if (n2r or math.inf) <= (n2t or math.inf) else "2 threads"
        self.results[scene + ":winners"] = (win_chute, win_lammps, extra)

    # ------------------------------------------------------------------ report
    def section(self):
        L = ["## 8. The cost of a given accuracy, against LAMMPS\n",
             f"N = {self.n} (the tiled start of section 1, settled per scene and seed), {self.span:g} s of simulated "
             f"time per run from each of {len(self.seeds)} seeds, KE sampled every {SAMPLE_EVERY} s. KE error: the "
             "run's mean T + T_r over its own code's reference from the same start (chute-sim: velocity Verlet, "
             "contact_onset resolved; LAMMPS: velocity Verlet), mean over the seeds (per seed in brackets). "
             "Restitution error: the largest |e(dt) - e| of a head-on pair with the scene's constants at 1 m/s, over "
             f"4 touch phases. Accurate: |KE error| <= {KE_TOLERANCE * 100:g} % and restitution error <= "
             f"{RESTITUTION_TOLERANCE:g}. Cost: wall seconds per simulated second, one thread, median over the "
             "seeds.\n"]
        for scene in SCENES:
            rows = self.results.get(scene)
            if not rows:
                continue
            L.append(f"### {scene}: {SCENES[scene]['title']}\n")
            L.append(f"References: dt = {REFERENCE_DT[scene] * (4 if self.quick else 1):g} s in both codes.\n")
            L.append("| code / method | contact_onset | dt / s | KE error (per seed) | restitution error | "
                     "wall s per simulated s | accurate |")
            L.append("|---|---|---|---|---|---|---|")
            for r in rows:
                code = "LAMMPS (Debian), velocity Verlet" if r["method"] == "lammps" else f"chute-sim {r['method']}"
                per = ", ".join(f"{x * 100:+.2f}" for x in r["ke_errors"])
                L.append(f"| {code} | {r['onset'] or '-'} | {r['dt']:g} | {r['ke_error'] * 100:+.2f}% ({per}) | "
                         f"{r['restitution_error']:.1e} | {r['cost']:.3g} | {'yes' if r['accurate'] else 'no'} |")
            win_chute, win_lammps, extra = self.results[scene + ":winners"]
            L.append("")
            if not win_chute or not win_lammps:
                L.append(f"No accurate run for {'chute-sim' if not win_chute else 'LAMMPS'} on this ladder: no "
                         "ratio.\n")
                continue
            c1, l1 = win_chute["cost"], win_lammps["cost"]
            L.append(f"chute-sim's cheapest accurate run: {win_chute['method']} ({win_chute['onset']}) at dt = "
                     f"{win_chute['dt']:g} s, {c1:.3g} wall s per simulated s; LAMMPS's largest accurate dt: "
                     f"{win_lammps['dt']:g} s, {l1:.3g} wall s per simulated s.\n")
            L.append("| at equal accuracy | LAMMPS | chute-sim | LAMMPS / chute-sim | target |")
            L.append("|---|---|---|---|---|")
            L.append(f"| 1 thread, Debian's LAMMPS | {l1:.3g} | {c1:.3g} | {l1 / c1:.1f} | >= 10: "
                     f"{'yes' if l1 / c1 >= 10 else 'NO'} |")
            if "native_1" in extra:
                L.append(f"| 1 thread, native LAMMPS (seed {self.seeds[0]}) | {extra['native_1']:.3g} | "
                         f"{extra['chute_1_same_seed']:.3g} | {extra['native_1'] / extra['chute_1_same_seed']:.1f} | "
                         f">= 10: {'yes' if extra['native_1'] / extra['chute_1_same_seed'] >= 10 else 'NO'} |")
            if "lammps_2" in extra:
                L.append(f"| 2 cores, Debian's LAMMPS 2 ranks (seed {self.seeds[0]}) | {extra['lammps_2']:.3g} | "
                         f"{extra['chute_2']:.3g} | {extra['lammps_2'] / extra['chute_2']:.1f} | >= 10: "
                         f"{'yes' if extra['lammps_2'] / extra['chute_2'] >= 10 else 'NO'} |")
            if "native_2" in extra:
                L.append(f"| 2 cores, native LAMMPS {extra['native_2_how']} (seed {self.seeds[0]}) | "
                         f"{extra['native_2']:.3g} | {extra['chute_2']:.3g} | {extra['native_2'] / extra['chute_2']:.1f} "
                         f"| >= 10: {'yes' if extra['native_2'] / extra['chute_2'] >= 10 else 'NO'} |")
            L.append("")
        return L

    def figure(self, path):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        colours = {("velocity-verlet", "sampled"): "tab:green", ("velocity-verlet", "resolved"): "tab:red",
                   ("gear-3/16", "sampled"): "tab:orange", ("gear-3/16", "resolved"): "tab:olive",
                   ("verlet-exact-damping", "sampled"): "tab:brown", ("lammps", ""): "tab:blue"}
        floor = 1e-5
        scenes = [s for s in SCENES if self.results.get(s)]
        fig, axes = plt.subplots(1, len(scenes), figsize=(6.5 * len(scenes), 4.8), squeeze=False)
        for ax, scene in zip(axes[0], scenes):
            rows = self.results[scene]
            for key, colour in colours.items():
                sel = [r for r in rows if (r["method"], r["onset"]) == key and math.isfinite(r["ke_error"])]
                if not sel:
                    continue
                label = "LAMMPS velocity Verlet" if key[0] == "lammps" else f"chute-sim {key[0]} {key[1]}"
                xs, ys = [r["cost"] for r in sel], [max(abs(r["ke_error"]), floor) for r in sel]
                ax.loglog(xs, ys, "-", color=colour, label=label)
                for r, x, y in zip(sel, xs, ys):
                    ok = r["restitution_error"] <= RESTITUTION_TOLERANCE
                    ax.plot(x, y, "o" if ok else "x", color=colour, ms=6)
                    ax.annotate(f"{r['dt']:g}", (x, y), fontsize=6, xytext=(2, 3), textcoords="offset points")
            ax.axhline(KE_TOLERANCE, color="grey", ls="--", label="|KE error| = 2 %")
            ax.set_xlabel("wall seconds per simulated second (1 thread)")
            ax.set_ylabel(f"|mean KE error| vs own small-dt reference\n(below {floor:g} drawn at {floor:g})")
            ax.set_title(SCENES[scene]["short"], fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, title="o: restitution within 1e-3, x: not; runs a guard stopped left out",
                      title_fontsize=6)
        fig.suptitle(f"Accuracy against cost, N = {self.n} (labels: dt / s; bench/run_bench.py section 8)")
        fig.tight_layout()
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        fig.savefig(path, dpi=90)
