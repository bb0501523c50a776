#!/usr/bin/python3
"""Where a step's time goes at N = 4000 and at 10^6 discs: the per-disc pass and the pair loop
that follows each chunk of it, timed apart (docs/reports/performance.md).

Builds a copy of the committed source (git archive HEAD) with a timer around the two phases of
ChuteForces::begin_evaluation's serial loop (rdtsc, added by text substitution; it fails loudly
when that code has changed), then runs the benchmark's scene from a settled state tiled to
N = 4000 and 10^6 for velocity Verlet and Gear, alternating, and prints the medians (ns per
disc and step).
The timer is not in chute-sim itself: it would sit in the hot loop of every run.

usage: bench/phase_timing.py BENCH_OUT [--work DIR] [--reps R]
  BENCH_OUT: an output folder of scripts/benchmark.sh (its settle.h5; --quick is enough)
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = "/usr/bin/python3"
SCENE = os.path.join(ROOT, "configs", "paper-smooth-20.yaml")
RUNS = [(10, "gear-3/16", 5e-5, 7500), (2500, "gear-3/16", 5e-5, 200),
        (10, "velocity-verlet", 5e-4, 7500), (2500, "velocity-verlet", 5e-4, 200)]

LOOP = """      for (std::size_t from = 0; from < n;) {
        from = scan(from, all);
        if (!all.moved_far) follow(from);  // a stale list's pairs would only be dropped
      }"""
TIMED = """      for (std::size_t from = 0; from < n;) {
        const unsigned long long t0 = __rdtsc();
        const std::size_t before = from;
        from = scan(from, all);
        const unsigned long long t1 = __rdtsc();
        if (!all.moved_far) follow(from);  // a stale list's pairs would only be dropped
        phase_ticks[0] += t1 - t0, phase_ticks[1] += __rdtsc() - t1, phase_ticks[2] += from - before;
      }"""
HEADER = """#include <x86intrin.h>
#include <cstdio>
inline unsigned long long phase_ticks[3];
struct PhaseReport {
  ~PhaseReport() { std::fprintf(stderr, "PHASE_TICKS %llu %llu %llu\\n", phase_ticks[0], phase_ticks[1], phase_ticks[2]); }
};
inline PhaseReport phase_report;
"""


def tsc_hz():
    text = open("/proc/cpuinfo").read()
    m = re.search(r"cpu MHz\s*:\s*([0-9.]+)", text)  # tsc_known_freq: the TSC runs at this rate
    return float(m.group(1)) * 1e6


def build(work):
    src = os.path.join(work, "src")
    os.makedirs(src, exist_ok=True)
    archive = subprocess.run(["git", "-C", ROOT, "archive", "HEAD"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", src], input=archive, check=True)
    forces = os.path.join(src, "src", "chute_forces.hpp")
    text = open(forces).read()
    if LOOP not in text:
        sys.exit("phase_timing.py: ChuteForces::begin_evaluation's serial loop has changed; update LOOP")
    text = text.replace(LOOP, TIMED).replace("namespace chute {", HEADER + "namespace chute {", 1)
    open(forces, "w").write(text)
    b = os.path.join(work, "build")
    subprocess.run(["cmake", "-S", src, "-B", b, "-DCMAKE_BUILD_TYPE=Release"], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", b, "-j2", "--target", "chute-sim"], check=True, capture_output=True)
    return os.path.join(b, "chute-sim")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bench_out")
    ap.add_argument("--work", default=None)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    settle = os.path.join(a.bench_out, "settle.h5")
    if not os.path.exists(settle):
        sys.exit(f"phase_timing.py: {settle} missing: run scripts/benchmark.sh --quick --out {a.bench_out} first")
    work = a.work or tempfile.mkdtemp(prefix="chute-phase-")
    print(f"building a timed copy of HEAD in {work} ...", flush=True)
    chute = build(work)
    hz = tsc_hz()
    results = {run: [] for run in RUNS}
    for rep in range(a.reps):  # the four runs in turn, a.reps times: the machine's speed drifts
        for run in RUNS:
            results[run].append(timed_run(chute, settle, work, *run, hz))
    print(f"median of {a.reps} repetitions (ns per disc and step; the runs alternate):")
    print("| N | integrator | steps | per-disc pass | pair loop | particle-steps/s |")
    print("|---|---|---|---|---|---|")
    for (k, integ, dt, steps), rows in results.items():
        scan, follow, rate = (statistics.median(r[c] for r in rows) for c in range(3))
        print(f"| {400 * k} | {integ} | {steps} | {scan:.2f} | {follow:.2f} | {rate:.3g} |")


def timed_run(chute, settle, work, k, integ, dt, steps, hz):
    start = os.path.join(work, f"start-{k}.h5")
    if not os.path.exists(start + ".length"):
        res = subprocess.run([PY, os.path.join(ROOT, "bench", "make_start.py"), settle, str(k), start],
                             check=True, capture_output=True, text=True)
        open(start + ".length", "w").write(res.stdout.split()[1])
    length_r = float(open(start + ".length").read())
    out = os.path.join(work, "run.h5")
    cmd = [chute, "run", SCENE, "--overwrite", "-o", out, "--set", "initial.kind=file",
           "--set", f"initial.file={start}", "--set", f"chute.length_R={length_r!r}",
           "--set", f"integration.integrator={integ}", "--set", f"integration.dt={dt!r}",
           "--set", f"integration.steps={steps}", "--set", "output.energy_interval=0",
           "--set", "output.trajectory_interval=0", "--set", f"output.flush_interval={steps}"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"run failed ({res.returncode}): {' '.join(cmd)}\n{res.stderr}")
    os.remove(out)
    ticks = re.search(r"PHASE_TICKS (\d+) (\d+) (\d+)", res.stderr)
    rate = re.search(r"([0-9.e+]+) particle-steps/s", res.stderr + res.stdout)
    scan, follow, discs = (float(x) for x in ticks.groups())
    return scan / discs / hz * 1e9, follow / discs / hz * 1e9, float(rate.group(1))

if __name__ == "__main__":
    main()
