"""Reads a chute-sim output file back and checks every dataset's shape and the physical
invariants a run must satisfy. Exit 0 when all hold; prints each failure otherwise.

usage: /usr/bin/python3 check_run_output.py OUT.h5 N STEPS ENERGY_EVERY FRAME_EVERY DT
"""
import sys

import h5py
import numpy as np

path = sys.argv[1]
n, steps, energy_every, frame_every = (int(a) for a in sys.argv[2:6])
dt = float(sys.argv[6])
failures = []


def expect(ok, what):
    if not ok:
        failures.append(what)


with h5py.File(path, "r") as f:
    frames = steps // frame_every + 1
    samples = steps // energy_every + 1
    flow = f["particles/flow"]
    for name, shape in [("position", (frames, n, 2)), ("velocity", (frames, n, 2)),
                        ("image", (frames, n, 2)), ("angular_velocity", (frames, n))]:
        value = flow[name]["value"]
        expect(value.shape == shape, f"{name}/value shape {value.shape} != {shape}")
        expect(flow[name]["step"].shape == (frames,), f"{name}/step shape")
        expect(np.array_equal(flow[name]["step"][()], np.arange(frames) * frame_every), f"{name}/step values")
        expect(np.allclose(flow[name]["time"][()], flow[name]["step"][()] * dt, rtol=1e-12), f"{name}/time = step * dt")
    for name in ["radius", "mass", "moment_of_inertia"]:
        expect(flow[name].shape == (n,), f"{name} shape {flow[name].shape}")
    expect(flow["position/value"].attrs["unit"] == "m", "position unit")
    expect(flow["velocity/value"].attrs["unit"] == "m/s", "velocity unit")

    length = float(flow["box/edges"][0])
    params = f["parameters"]
    expect(abs(params.attrs["chute_length_m"] - length) < 1e-9, "box edge = chute_length_m")
    expect(params.attrs["integrator"] in ("gear-3/16", "gear-3/20", "velocity-verlet"), "integrator named")
    expect("friction" in params.attrs["effect_set"], "effect set recorded")
    expect(len(params.attrs["kernel"]) > 0, "kernel named")
    expect(params["run_status"].attrs["status"] == "completed", "run completed")
    expect(params["run_status"].attrs["last_step"] == steps, "last_step")
    scene = params["scene_yaml"].asstr()[()]
    expect("angle_deg" in scene, "verbatim scene stored")
    resolved = params["scene_resolved_yaml"].asstr()[()]
    expect("gamma_N" in resolved and "flush_interval" in resolved, "resolved scene has every key")

    x = flow["position/value"][()]
    expect(np.all((x[:, :, 0] >= 0) & (x[:, :, 0] < length)), "wrapped x in [0, L)")
    bed = f["particles/bed"]
    expect(bed["position"].shape[1] == 2 and bed["radius"].shape == (bed["position"].shape[0],), "bed shapes")
    # Nothing tunnels below the bed: every centre stays above the bed's centre line.
    expect(np.all(x[:, :, 1] > 0), "all discs above the bed line")

    energy = f["observables/energy"]
    names = ["kinetic_translational", "kinetic_rotational", "elastic", "potential_gravity",
             "dissipated_normal", "dissipated_tangential", "total"]
    series = {}
    for name in names:
        expect(energy[name]["value"].shape == (samples,), f"energy {name} shape {energy[name]['value'].shape}")
        expect(energy[name]["value"].attrs["unit"] == "J", f"energy {name} unit")
        series[name] = energy[name]["value"][()]
    parts = sum(series[k] for k in names[:-1])
    expect(np.allclose(parts, series["total"], rtol=1e-12, atol=1e-9), "total = sum of parts")
    # Dissipated energies are cumulative and never decrease; kinetic energies are >= 0.
    for k in ["dissipated_normal", "dissipated_tangential"]:
        expect(np.all(np.diff(series[k]) >= -1e-9), f"{k} non-decreasing")
    expect(np.all(series["kinetic_translational"] >= 0), "T >= 0")
    # Energy balance from the file alone (docs/model.md): Gear at dt = 5e-5 s closes it to ~0.05% of the
    # dissipated energy (tests/physics/test_energy_balance.cpp); 1% leaves room for other scenes.
    dissipated = series["dissipated_normal"][-1] + series["dissipated_tangential"][-1]
    residual = np.max(np.abs(series["total"] - series["total"][0]))
    expect(dissipated > 0, "energy was dissipated")
    expect(residual < 0.01 * dissipated, f"energy residual {residual:.3g} J vs dissipated {dissipated:.3g} J")
    # Trajectory and energy agree: T from the last frame equals the energy series at that step.
    v = flow["velocity/value"][-1]
    m = flow["mass"][()]
    t_frame = 0.5 * np.sum(m * np.sum(v * v, axis=1))
    last_step = flow["position/step"][-1]
    idx = np.searchsorted(energy["total/step"][()], last_step)
    expect(abs(t_frame - series["kinetic_translational"][idx]) <= 1e-9 * max(1.0, t_frame), "T from frame = T series")

for failure in failures:
    print("FAIL:", failure)
print(f"{len(failures)} failures")
sys.exit(1 if failures else 0)
