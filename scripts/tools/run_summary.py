"""One line per chute-sim output file: how the run ended, the kinetic energies, and the
energy-balance residual |E(t) - E(0)| relative to the energy dissipated (MODEL.md).

usage: /usr/bin/python3 scripts/run_summary.py OUT.h5 [OUT.h5 ...]
"""
import sys

import h5py
import numpy as np

print(f"{'file':44s} {'status':18s} {'t_end/s':>8s} {'T_end/J':>10s} {'T_max/J':>10s} {'Trot_max/J':>10s} {'max|res|/diss':>13s}")
for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        status = f["parameters/run_status"].attrs["status"]
        e = f["observables/energy"]
        t = e["total/time"][()]
        T = e["kinetic_translational/value"][()]
        Tr = e["kinetic_rotational/value"][()]
        total = e["total/value"][()]
        diss = e["dissipated_normal/value"][-1] + e["dissipated_tangential/value"][-1]
        res = np.max(np.abs(total - total[0])) / diss if diss > 0 else float("nan")
        print(f"{path:44s} {status:18s} {t[-1]:8.2f} {T[-1]:10.4g} {T.max():10.4g} {Tr.max():10.4g} {res:13.3g}")
