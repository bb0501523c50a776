#!/usr/bin/python3
"""One line per chute-sim output file: how the run ended, the kinetic energies, and the
energy-balance residual.

usage: /usr/bin/python3 scripts/tools/run_summary.py OUT.h5 [OUT.h5 ...]
Columns: file, status (/parameters/run_status), t_end/s (last energy sample), T_end/J and
T_max/J (translational kinetic energy, last and largest), Trot_max/J (rotational, largest),
max|res|/play: the largest energy-balance residual over the energy samples,
    max_t |E(t) - E(0)| / E_play(t),
E = total energy, E(0) its first sample, relative to the energy in play at the same sample,
E_play = dissipated (normal + tangential) + kinetic (translational + rotational) + elastic:
the simulator's own guard's definition (guards.max_energy_residual), computed by
chute_data.max_energy_residual (scripts/analysis/chute_data.py), as in summarize.py's
max_energy_residual column. (Until the scripts were regrouped this column was
max |E(t) - E(0)| / the energy dissipated by the end, header max|res|/diss.)
A file that cannot be read gets a line with status "unreadable".
"""
import argparse
import os
import sys

import numpy as np

# the shared reader, scripts/analysis/chute_data.py
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "analysis"))
import chute_data as cd  # noqa: E402


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="*", metavar="OUT.h5")
    a = ap.parse_args(argv[1:])
    print(f"{'file':44s} {'status':18s} {'t_end/s':>8s} {'T_end/J':>10s} {'T_max/J':>10s} {'Trot_max/J':>10s} {'max|res|/play':>13s}")
    nan = float("nan")
    for path in a.files:
        r = cd.load(path)
        if r is None:
            print(f"{path:44s} {'unreadable':18s} {nan:8.2f} {nan:10.4g} {nan:10.4g} {nan:10.4g} {nan:13.3g}")
            continue
        t, T = r.E("kinetic_translational")
        _, Tr = r.E("kinetic_rotational")
        t_end = float(t[-1]) if len(t) else nan
        T_end, T_max = (float(T[-1]), float(np.max(T))) if len(T) else (nan, nan)
        Tr_max = float(np.max(Tr)) if len(Tr) else nan
        res = cd.max_energy_residual(r)
        print(f"{path:44s} {r.status:18s} {t_end:8.2f} {T_end:10.4g} {T_max:10.4g} {Tr_max:10.4g} {res:13.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
