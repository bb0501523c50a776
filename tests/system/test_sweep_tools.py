#!/usr/bin/python3
"""The sweep tool as an attacker and a careless user meet it (ctest label tools): scripts/sweep
with a real chute-sim, real shells (xargs, GNU parallel), real damaged files and real full disks.

  hostile_names   a sweep file, its scene and its output folder named with spaces, quotes, $(),
                  backticks, ;, .., % and non-ASCII run correctly through xargs and GNU parallel;
                  no command in a name runs and nothing outside the sweep's folder changes
  hostile_values  axis values, variant labels and variant values holding shell syntax are
                  refused before any run (or passed to chute-sim as one argument)
  control_chars   a line break or tab in a path or a Slurm option is refused before anything is
                  written; the sbatch scripts hold no user text outside quoted words
  damaged         a complete task whose file is damaged is not complete: status and gather name
                  it and exit 3, gather.json says so, `sweep run` keeps the file byte for byte
  changed_inputs  a base scene or start file edited after tasks ran is refused by run and task
                  (exit 4) before any run: a sweep never mixes physics
  full_disk       a resume refused for a full disk (exit 4) never falls back to a fresh run; the
                  file is kept and resumes once there is room; gather and run on a full disk exit 4
                  with one line and leave no partial file
  hostile_files   chute-sim run, verify, export (every format), cg and scripts/tools/render (a
                  picture, PNG frames, a movie through ffmpeg) on files and folders named with
                  the same characters: each runs correctly and writes where it was told
  bad_inputs      runs/ that is a file, a sweep file that is not UTF-8, an exponent of 1e999999999:
                  a clear exit 2 or 4, never a traceback

usage: test_sweep_tools.py WORKDIR [CASE ...]   (CHUTE_BIN: the chute-sim binary)
"""
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
import hostile_support as h  # noqa: E402
import sweep_support as s  # noqa: E402

WORK = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "/tmp/sweep-tools-test"

def case_hostile_names():
    base = s.fresh_dir(os.path.join(WORK, "hostile"))
    d, scene = h.hostile_folder(base, h.HOSTILE)
    f = h.two_run_sweep(os.path.join(d, f"sweep {h.HOSTILE}.yaml"), os.path.basename(scene), os.path.join(d, "unused"),
            extra='name: "s{seed} $(touch canary-name)"\n')
    os.chdir(base)
    for launcher in ("xargs", "parallel"):
        out = os.path.join(d, f"out {launcher} {h.HOSTILE}")
        before = h.snapshot(base, out)
        r = s.sweep("run", f, "--out", out, "--jobs", 2, "--launcher", launcher)
        s.check_exit(r, 0, f"{launcher}: the hostile sweep")
        s.check("all 2 tasks complete" in r.stdout, f"{launcher}: every task complete", r.stdout)
        rows = s.summary_rows(out)
        s.check([x["failed"] for x in rows] == ["false", "false"], f"{launcher}: the summary", str(rows))
        for x in rows:
            h5 = os.path.join(out, x["output"])
            s.check(os.path.isfile(h5), f"{launcher}: the run file {h5}")
            v = subprocess.run([s.binary(), "verify", h5], capture_output=True, text=True)
            s.check(v.returncode == 0 and "run status completed" in v.stdout, f"{launcher}: {h5} verifies", v.stdout)
        s.check(h.canaries(base) == [], f"{launcher}: a command in a name ran", str(h.canaries(base)))
        after = h.snapshot(base, out)
        s.check(before == after, f"{launcher}: something outside the sweep's folder changed",
                str(set(before.items()) ^ set(after.items())))
        st = s.sweep("status", f, "--out", out)
        s.check_exit(st, 0, f"{launcher}: status")
    # the output folder of the sweep file itself (not --out), through the default launcher
    out = os.path.join(d, f"own {h.HOSTILE}")
    f2 = h.two_run_sweep(os.path.join(d, "own.yaml"), scene, out)
    s.check_exit(s.sweep("run", f2, "--jobs", 2), 0, "the sweep file's own hostile output folder")
    s.check(h.canaries(base) == [], "a command in the output: value ran")


def case_hostile_files():
    base = s.fresh_dir(os.path.join(WORK, "files"))
    d, scene = h.hostile_folder(base, h.HOSTILE)
    os.chdir(base)
    before = h.snapshot(base, d)
    run = os.path.join(d, f"run {h.HOSTILE}.h5")

    def ok(cmd, what):
        r = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
        h.no_traceback(r, what)
        s.check(r.returncode == 0, f"{what}: exit {r.returncode}", r.stdout[-2000:] + r.stderr[-2000:])

    ok([s.binary(), "run", scene, "--set", "integration.end_time=0.5", "-q", "-o", run], "run")
    ok([s.binary(), "verify", run], "verify")
    outputs = {"extxyz": os.path.join(d, f"x {h.HOSTILE}.extxyz"),
               "lammps-dump": os.path.join(d, f"l {h.HOSTILE}.lammpstrj")}
    for fmt, out in outputs.items():
        ok([s.binary(), "export", run, "--format", fmt, "-q", "-o", out], f"export {fmt}")
    xdmf = os.path.join(d, f"v {h.HOSTILE}.xdmf")
    ok([s.binary(), "export", run, "--xdmf", "-q", "-o", xdmf], "export --xdmf")
    cg = os.path.join(d, f"cg {h.HOSTILE}.h5")
    ok([s.binary(), "cg", run, "-q", "-o", cg], "cg")
    render = os.path.join(s.REPO, "scripts", "tools", "render")
    picture, frames, movie = (os.path.join(d, f"{k} {h.HOSTILE}{e}") for k, e in (("t", ".png"), ("f", ""), ("m", ".mp4")))
    ok([render, run, "--frame", "0.3", "-q", "-o", picture], "render --frame")
    ok([render, run, "--png", frames, "-q"], "render --png")
    ok([render, run, "-q", "-o", movie], "render (a movie through ffmpeg)")
    os.chdir(d)   # names ffmpeg could read as an option or a protocol are file names in this folder
    ok([render, run, "-q", "--output=-y.mp4"], "render --output=-y.mp4")
    ok([render, run, "-q", "-o", "pipe:1.mp4"], "render -o pipe:1.mp4")
    os.chdir(base)
    for name in ("-y.mp4", "pipe:1.mp4"):
        outputs[name] = os.path.join(d, name)
    for path in list(outputs.values()) + [xdmf, cg, picture, movie]:
        s.check(os.path.isfile(path) and os.path.getsize(path) > 0, f"written where it was told: {path}",
                str(os.listdir(d)))
    s.check(any(x.endswith(".png") for x in os.listdir(frames)), "the PNG frames", str(os.listdir(frames)))
    ok([s.binary(), "verify", cg], "verify of the coarse-grained file")
    s.check(h.canaries(base) == [], "a command in a name ran", str(h.canaries(base)))
    s.check(h.snapshot(base, d) == before, "something outside the folder changed")


HOSTILE_VALUES = [
    ("an axis value with $()", "axes:\n  bed.type: [smooth, \"$(touch canary-dollar)\"]\n"),
    ("an axis value with ;", "axes:\n  bed.type: [smooth, \"smooth; touch canary-semi\"]\n"),
    ("an axis value with backticks", "axes:\n  seed: [1, \"`touch canary-tick`\"]\n"),
    ("a variant label with $()", "axes:\n  kind:\n    \"a$(touch canary-dollar)\": {seed: 1}\n"),
    ("a variant value with backticks", "axes:\n  kind:\n    a: {bed.type: \"`touch canary-tick`\"}\n"),
    ("a set value with $()", "set:\n  bed.type: \"$(touch canary-dollar)\"\naxes:\n  seed: [1, 2]\n"),
]


def case_hostile_values():
    d = s.fresh_dir(os.path.join(WORK, "values"))
    os.chdir(d)
    for i, (what, text) in enumerate(HOSTILE_VALUES):
        out = os.path.join(d, f"out{i}")
        f = s.write(os.path.join(d, f"v{i}.yaml"), f"scene: {json.dumps(s.QUICK)}\noutput: {json.dumps(out)}\n{text}")
        for launcher in ("xargs", "parallel"):
            r = s.sweep("run", f, "--jobs", 2, "--launcher", launcher)
            h.no_traceback(r, what)
            s.check_exit(r, 2, f"{what} ({launcher})")
            s.check("nothing was run" in r.stderr or "may hold only" in r.stderr, f"{what}: refused before any run",
                    r.stderr)
            s.check(not os.path.exists(os.path.join(out, "runs")), f"{what}: nothing was run")
        s.check(h.canaries(d) == [], f"{what}: the value ran as a command", str(h.canaries(d)))


def case_control_chars():
    d = s.fresh_dir(os.path.join(WORK, "control"))
    os.chdir(d)
    f = h.two_run_sweep(os.path.join(d, "plain.yaml"), s.QUICK, os.path.join(d, "out"))
    for bad in ("o\nrm -rf x", "o\tx", "o\rx"):
        out = os.path.join(d, bad)
        for cmd in (["run", f, "--out", out], ["expand", f, "--out", out], ["submit", f, "--out", out, "--dry-run"]):
            r = s.sweep(*cmd)
            h.no_traceback(r, f"{cmd[0]} --out {bad!r}")
            s.check_exit(r, 2, f"{cmd[0]} --out {bad!r}")
            s.check("control character" in r.stderr and "\n" not in r.stderr.strip(),
                    f"{cmd[0]} --out {bad!r}: one line naming the character", r.stderr)
            s.check(not os.path.lexists(out), f"{cmd[0]} --out {bad!r}: nothing was created")
    named = os.path.join(d, "sweep\n#SBATCH --wrap=touch canary-x.yaml")
    shutil.copy(f, named)
    r = s.sweep("submit", named, "--dry-run")
    s.check_exit(r, 2, "a sweep file whose name holds a line break")
    s.check(not os.path.exists(os.path.join(d, "out")), "a sweep file whose name holds a line break: nothing written")
    for opt, value in (("--partition", "debug\n#SBATCH --wrap=touch canary-p"), ("--time", "01:00:00\ntouch canary-t"),
                       ("--mem", "1G; touch canary-m"), ("--partition", "a b")):
        r = s.sweep("submit", f, opt, value, "--dry-run")
        h.no_traceback(r, f"{opt} {value!r}")
        s.check_exit(r, 1, f"submit {opt} {value!r}")
        s.check(f"{opt}:" in r.stderr and "valid:" in r.stderr, f"submit {opt} {value!r}: the valid form", r.stderr)
        s.check(not os.path.exists(os.path.join(d, "out", "slurm")), f"submit {opt} {value!r}: no script written")
    # sbatch reads % and \\ in a log's path as file-name patterns: refused before anything is written
    for special in ("%", "\\"):
        out = os.path.join(d, f"out {special}j")
        r = s.sweep("submit", f, "--out", out, "--dry-run")
        s.check_exit(r, 2, f"submit into a folder with {special}")
        s.check(repr(special) in r.stderr and "sweep run takes it" in r.stderr, f"the refusal names {special}", r.stderr)
        s.check(not os.path.lexists(out), f"submit into a folder with {special}: nothing written")
    # a hostile folder: the scripts hold it only inside quoted words, never in a directive
    out = os.path.join(d, f"out {h.HOSTILE_SHELL}")
    r = s.sweep("submit", f, "--out", out, "--dry-run")
    s.check_exit(r, 0, "submit --dry-run into a hostile folder")
    for name in ("array.sbatch", "gather.sbatch"):
        path = os.path.join(out, "slurm", name)
        s.check(subprocess.run(["bash", "-n", path]).returncode == 0, f"{name}: bash reads it")
        lines = open(path, encoding="utf-8").read().splitlines()
        for line in lines:
            if line.startswith("#"):
                s.check(out not in line and h.HOSTILE_SHELL not in line, f"{name}: the folder in a comment or directive",
                        line)
        words = [w for line in lines if not line.startswith("#") for w in shlex.split(line)]
        s.check(out in words or any(w == out for w in words), f"{name}: the folder as one shell word", str(words))
    s.check(h.canaries(d) == [], "a command in a name ran", str(h.canaries(d)))


def case_damaged():
    d = s.fresh_dir(os.path.join(WORK, "damaged"))
    out = os.path.join(d, "out")
    f = h.two_run_sweep(os.path.join(d, "two.yaml"), s.QUICK, out, end=1)
    s.check_exit(s.sweep("run", f, "--jobs", 2), 0, "the sweep")
    s.check(json.load(open(os.path.join(out, "summary", "gather.json")))["exit_code"] == 0, "gather.json: exit 0")
    h5 = os.path.join(out, "runs", "seed=1.h5")
    h.flip_chunk_bytes(h5, "particles/flow/velocity/value", 1)
    damaged = h.digest(h5)
    v = subprocess.run([s.binary(), "verify", h5], capture_output=True, text=True)
    s.check(v.returncode == 4 and "damaged" in v.stdout, "chute-sim verify finds the damage", v.stdout + v.stderr)
    st = s.sweep("status", f)
    h.no_traceback(st, "status")
    s.check_exit(st, 3, "status with a damaged file")
    s.check("1 complete, 1 damaged" in st.stdout and f"damaged: task 0 (seed=1), {h5}" in st.stdout
            and "velocity" in st.stdout, "status names the damaged file and rows", st.stdout)
    g = s.sweep("gather", f)
    h.no_traceback(g, "gather")
    s.check_exit(g, 3, "gather with a damaged file")
    s.check("1 of 2 tasks failed" in g.stderr and "damaged" in g.stderr, "gather names the damaged task", g.stderr)
    result = json.load(open(os.path.join(out, "summary", "gather.json")))
    s.check(result["exit_code"] == 3 and result["failed_tasks"][0]["status"] == "damaged", "gather.json", str(result))
    row = s.summary_rows(out)[0]
    s.check(row["failed"] == "true" and row["status"] == "damaged" and row["mean_vx"] == "nan",
            "the summary row: failed, damaged, no observable read from it", str(row))
    r = s.sweep("run", f, "--jobs", 2)
    h.no_traceback(r, "run")
    s.check_exit(r, 3, "run over a damaged file")
    s.check("kept as it is" in r.stderr + r.stdout, "the run says the file is kept", r.stderr + r.stdout)
    s.check(h.digest(h5) == damaged, "the damaged file is kept byte for byte")
    rec = s.record(out, "seed=1")
    s.check(len(rec["attempts"]) == 1 and "damaged" in rec.get("refused", ""), "no attempt over the damaged file",
            str(rec))
    # moved aside, the task runs anew
    os.rename(h5, h5 + ".damaged")
    s.check_exit(s.sweep("run", f, "--jobs", 2), 0, "the sweep with the damaged file moved aside")
    s.check(s.sweep("status", f).returncode == 0, "status: all complete")


SCENE_WITH_START = """chute:
  angle_deg: 20
  length_R: 40
  gravity: 0
bed:
  type: none
particles:
  radius: 10.0
  mass: 1.0
effects:
  normal_damping: true
  friction: none
initial:
  kind: file
  file: start.csv
integration:
  integrator: gear-3/20
  dt: 1.0e-4
  end_time: 0.2
output:
  energy_interval: 10
  trajectory_interval: 100
"""


def runs(out):
    return sorted(x for x in os.listdir(os.path.join(out, "runs")) if x.endswith(".h5"))


def case_changed_inputs():
    d = s.fresh_dir(os.path.join(WORK, "changed"))
    out = os.path.join(d, "out")
    scene = os.path.join(d, "base.yaml")
    shutil.copy(s.QUICK, scene)
    f = s.write(os.path.join(d, "four.yaml"), f"scene: base.yaml\noutput: {out}\nset:\n  integration.end_time: 0.3\n"
                "axes:\n  seed: 1..4\n")
    s.check_exit(s.sweep("expand", f, "-q"), 0, "expand")
    for i in (0, 1):
        s.check_exit(s.sweep("task", f, i), 0, f"task {i}")
    text = open(scene).read()
    s.write(scene, text.replace("angle_deg: 20", "angle_deg: 30"))
    r = s.sweep("run", f, "--jobs", 2)
    h.no_traceback(r, "run")
    s.check_exit(r, 4, "run after the base scene changed")
    s.check(scene in r.stderr and "changed" in r.stderr, "the refusal names the scene", r.stderr)
    r = s.sweep("task", f, 2)
    s.check_exit(r, 4, "task 2 after the base scene changed")
    s.check(scene in r.stderr, "the task's refusal names the scene", r.stderr)
    s.check(runs(out) == ["seed=1.h5", "seed=2.h5"], "no task ran at 30 degrees", str(runs(out)))
    s.write(scene, text)
    s.check_exit(s.sweep("run", f, "--jobs", 2), 0, "the sweep with the scene restored")
    import h5py
    for k in range(1, 5):
        with h5py.File(os.path.join(out, "runs", f"seed={k}.h5"), "r") as run:
            stored = run["parameters"].attrs.get("scene_resolved_yaml")
            stored = stored if stored is not None else run["parameters/scene_resolved_yaml"][()]
            stored = stored.decode() if isinstance(stored, bytes) else str(stored)
        s.check("angle_deg: 20" in stored, f"task {k - 1} ran at 20 degrees", stored[:400])
    # a start file edited after a task ran
    d2 = os.path.join(d, "start")
    os.makedirs(d2)
    shutil.copy(os.path.join(s.REPO, "configs", "two-discs.csv"), os.path.join(d2, "start.csv"))
    s.write(os.path.join(d2, "scene.yaml"), SCENE_WITH_START)
    out2 = os.path.join(d2, "out")
    f2 = s.write(os.path.join(d2, "sweep.yaml"), f"scene: scene.yaml\noutput: {out2}\naxes:\n  seed: [1, 2]\n")
    s.check_exit(s.sweep("expand", f2, "-q"), 0, "expand with a start file")
    s.check_exit(s.sweep("task", f2, 0), 0, "task 0 with a start file")
    csv = os.path.join(d2, "start.csv")
    lines = open(csv).read().splitlines()
    s.write(csv, "\n".join(lines[:-1] + [lines[-1].replace("1", "2", 1)]) + "\n")
    r = s.sweep("run", f2, "--jobs", 2)
    s.check_exit(r, 4, "run after the start file changed")
    s.check(csv in r.stderr, "the refusal names the start file", r.stderr)
    s.check(runs(out2) == ["seed=1.h5"], "no task ran with the edited start", str(runs(out2)))


def case_full_disk():
    d = s.fresh_dir(os.path.join(WORK, "full"))
    with h.tmpfs(os.path.join(d, "disk"), "8m") as disk:
        if disk is None:
            return
        out = os.path.join(disk, "out")
        f = s.write(os.path.join(d, "long.yaml"), f"scene: {s.QUICK}\noutput: {out}\nset:\n"
                    "  integration.end_time: 100\n  output.flush_interval: 2000\naxes:\n  seed: [7]\n")
        s.check_exit(s.sweep("expand", f, "-q"), 0, "expand")
        h5 = os.path.join(out, "runs", "seed=7.h5")
        env = dict(os.environ, CHUTE_BIN=s.binary())
        p = subprocess.Popen(["/usr/bin/python3", s.SWEEP, "task", f, "0"], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
        s.wait_for(lambda: os.path.exists(h5), 30, "the run file")
        time.sleep(1.5)   # past its first checkpoints (one every 2000 steps)
        p.send_signal(signal.SIGINT)
        text = p.communicate(timeout=60)[0]
        s.check(p.returncode == 5, "the task stopped by SIGINT exits 5", text)
        kept = h.digest(h5)
        filler = h.fill(disk, leave=128 * 1024)   # room for the records, none for a copy of the run
        r = s.sweep("task", f, 0)
        h.no_traceback(r, "task on a full disk")
        s.check_exit(r, 4, "a resume refused for the full disk")
        s.check(h.digest(h5) == kept, "the interrupted run is kept byte for byte")
        actions = [(a["action"], a["exit_code"]) for a in s.record(out, "seed=7")["attempts"]]
        s.check(actions == [("fresh", 5), ("resume", 4)], "no fresh run after the refused resume", str(actions))
        # gather and run on the disk full to the last byte: one line, exit 4, no partial file
        h.fill(disk)
        for cmd in (["gather", f], ["run", f, "--jobs", 1]):
            r = s.sweep(*cmd)
            h.no_traceback(r, f"{cmd[0]} on a full disk")
            s.check_exit(r, 4, f"{cmd[0]} on a full disk")
            s.check("No space left on device" in r.stderr, f"{cmd[0]}: the message names the cause", r.stderr)
            left = [os.path.join(dd, x) for dd, _, xs in os.walk(out) for x in xs if ".tmp-" in x]
            s.check(left == [], f"{cmd[0]}: partial files left", str(left))
        s.check(h.digest(h5) == kept, "the interrupted run is still kept")
        for extra in (filler, os.path.join(disk, "filler")):
            if os.path.exists(extra):
                os.remove(extra)
        r = s.sweep("task", f, 0, timeout=300)
        s.check_exit(r, 0, "the task with room again")
        actions = [(a["action"], a["exit_code"]) for a in s.record(out, "seed=7")["attempts"]]
        s.check(actions[-1] == ("resume", 0) and "fresh" not in [a for a, _ in actions[1:]],
                "it resumed the kept file", str(actions))


def case_bad_inputs():
    d = s.fresh_dir(os.path.join(WORK, "bad"))
    out = os.path.join(d, "out")
    f = h.two_run_sweep(os.path.join(d, "two.yaml"), s.QUICK, out)
    s.check_exit(s.sweep("expand", f, "-q"), 0, "expand")
    s.write(os.path.join(out, "runs"), "not a folder\n")
    for cmd in (["run", f, "--jobs", 2], ["task", f, 0]):
        r = s.sweep(*cmd)
        h.no_traceback(r, f"{cmd[0]} with runs/ a file")
        s.check_exit(r, 4, f"{cmd[0]} with runs/ a file")
        s.check(os.path.join(out, "runs") in r.stderr and "not a folder" in r.stderr,
                f"{cmd[0]}: the message names runs/", r.stderr)
    os.remove(os.path.join(out, "runs"))
    os.makedirs(os.path.join(out, "summary"))
    os.rmdir(os.path.join(out, "summary"))
    s.write(os.path.join(out, "summary"), "not a folder\n")
    r = s.sweep("gather", f)
    h.no_traceback(r, "gather with summary/ a file")
    s.check_exit(r, 4, "gather with summary/ a file")
    bad = os.path.join(d, "latin1.yaml")
    with open(bad, "wb") as g:
        g.write(f"scene: {s.QUICK}\noutput: {out}\n# caf\xe9\naxes:\n  seed: [1]\n".encode("latin-1"))
    r = s.sweep("run", bad)
    h.no_traceback(r, "a sweep file that is not UTF-8")
    s.check_exit(r, 2, "a sweep file that is not UTF-8")
    s.check(f"{bad}:3:" in r.stderr and "UTF-8" in r.stderr, "the message names the line", r.stderr)
    for axis in ("[1e999999999, 2e999999999, ..., 4e999999999]", "[1, 2, ..., 1e999999999]"):
        big = s.write(os.path.join(d, "big.yaml"), f"scene: {s.QUICK}\noutput: {out}\naxes:\n  chute.angle_deg: {axis}\n")
        r = s.sweep("run", big, timeout=60)
        h.no_traceback(r, f"axis {axis}")
        s.check_exit(r, 2, f"axis {axis}")
        s.check("big.yaml:4:" in r.stderr and "1e999999999" in r.stderr, f"axis {axis}: the message", r.stderr)


CASES = {"hostile_names": case_hostile_names, "hostile_values": case_hostile_values,
         "control_chars": case_control_chars, "damaged": case_damaged, "changed_inputs": case_changed_inputs,
         "full_disk": case_full_disk, "hostile_files": case_hostile_files, "bad_inputs": case_bad_inputs}

if __name__ == "__main__":
    sys.exit(s.main(CASES, sys.argv[1:]))
