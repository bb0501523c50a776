#!/usr/bin/python3
"""Reads a text export of a run back with ASE (python3-ase, an independent reader) and compares it
with the run's file read by h5py.

    extxyz_check.py extxyz RUN.extxyz RUN.h5
    extxyz_check.py lammps-dump RUN.lammpstrj RUN.h5

Checks the frame count (the file's complete frames), every frame's positions (x, y exactly, z = 0) and, for the extended XYZ,
velocities (OVITO's velo exactly, and ASE's get_velocities() from momenta and masses), masses,
radii, angular velocities, ids and types, the cell (L along x, the height along y from
the lowest bed disc bottom to the highest disc top of any frame, 1 along z), periodicity along x
only, and each frame's time and step. Exit 0 and one summary line when all match, 1 otherwise.
"""

import sys

from run_files import complete_frames


def main(fmt, text_path, run_path):
    import h5py
    import numpy as np
    import ase.io
    problems = []

    def expect(ok, what):
        if not ok:
            problems.append(what)

    f = h5py.File(run_path, "r")
    pos = f["particles/flow/position/value"]
    vel = f["particles/flow/velocity/value"]
    om = f["particles/flow/angular_velocity/value"]
    frames, n = complete_frames(f), pos.shape[1]
    rad = f["particles/flow/radius"][()]
    mass = f["particles/flow/mass"][()]
    bed, brad = f["particles/bed/position"][()], f["particles/bed/radius"][()]
    nbed = len(brad)
    length = float(f["parameters"].attrs["chute_length_m"])
    times = f["particles/flow/position/time"][:frames]
    steps = f["particles/flow/position/step"][:frames]
    lo = min([np.min(bed[:, 1] - brad)] if nbed else [np.inf])
    hi = max([np.max(bed[:, 1] + brad)] if nbed else [-np.inf])
    for k in range(frames):
        y = pos[k, :, 1]
        lo, hi = min(lo, np.min(y - rad)), max(hi, np.max(y + rad))

    images = ase.io.read(text_path, index=":", format="extxyz" if fmt == "extxyz" else "lammps-dump-text")
    expect(len(images) == frames, "%d frames read back, the file has %d" % (len(images), frames))
    for k, atoms in enumerate(images[:frames]):
        expect(len(atoms) == n + nbed, "frame %d: %d particles for %d + %d discs" % (k, len(atoms), n, nbed))
        r = atoms.get_positions()
        want = np.concatenate([pos[k], bed]) if nbed else pos[k][()]
        if fmt == "extxyz":
            origin = np.array([0.0, lo, -0.5])
            expect(np.array_equal(r[:, :2], want), "frame %d: positions differ (largest by %g m)" % (k, np.max(np.abs(r[:, :2] - want))))
            expect(np.all(r[:, 2] == 0), "frame %d: z is not 0" % k)
            v = atoms.arrays["velo"]
            expect(np.array_equal(v[:n, :2], vel[k]) and np.all(v[:, 2] == 0) and np.all(v[n:] == 0),
                   "frame %d: velocities differ" % k)
            # ASE's own names: get_velocities() is momenta / masses, the file's velocities to the
            # rounding of one product and one quotient, two units in the last place (exact for 1 kg).
            masses = atoms.get_masses()
            expect(np.array_equal(masses[:n], mass) and np.all(masses[n:] > 0), "frame %d: masses differ" % k)
            got = atoms.get_velocities()
            expect(np.allclose(got[:n, :2], vel[k], rtol=4.5e-16, atol=0) and np.all(got[:, 2] == 0)
                   and np.all(got[n:] == 0), "frame %d: ASE's get_velocities() differ (largest by %g m/s)"
                   % (k, np.max(np.abs(got[:n, :2] - vel[k]))))
            if np.all(mass == 1.0):
                expect(np.array_equal(got[:n, :2], vel[k]), "frame %d: get_velocities() not exact for 1 kg discs" % k)
            expect(np.array_equal(atoms.arrays["radius"], np.concatenate([rad, brad])), "frame %d: radii differ" % k)
            w = atoms.arrays["omega"]
            expect(np.array_equal(w[:n, 2], om[k]) and np.all(w[:, :2] == 0), "frame %d: angular velocities differ" % k)
            expect(np.array_equal(atoms.arrays["id"], np.arange(n + nbed)), "frame %d: ids are not 0 .. N+Nbed-1" % k)
            expect(np.array_equal(atoms.arrays["type"], np.r_[np.ones(n), 2 * np.ones(nbed)]), "frame %d: types" % k)
            expect(atoms.info.get("Time") == times[k] and atoms.info.get("step") == steps[k],
                   "frame %d: Time %r step %r, the file %r %r" % (k, atoms.info.get("Time"), atoms.info.get("step"), times[k], steps[k]))
            expect(np.allclose(atoms.info.get("Origin"), origin, rtol=0, atol=1e-12), "frame %d: Origin %r" % (k, atoms.info.get("Origin")))
        else:
            # ASE adds the box's lower corner back: positions come out as in the file.
            expect(np.allclose(r[:, :2], want, rtol=1e-15, atol=1e-12), "frame %d: positions differ (largest by %g m)"
                   % (k, np.max(np.abs(r[:, :2] - want))))
        cell = atoms.get_cell().array
        expect(np.allclose(cell, np.diag([length, hi - lo, 1.0]), rtol=1e-13, atol=1e-12),
               "frame %d: cell %s, expected diag(%r, %r, 1)" % (k, cell.tolist(), length, hi - lo))
        expect(list(atoms.get_pbc()) == [True, False, fmt != "extxyz"], "frame %d: pbc %s" % (k, list(atoms.get_pbc())))
        if len(problems) > 10:
            break
    for p in problems:
        print("extxyz_check: " + p, file=sys.stderr)
    if problems:
        return 1
    print("extxyz_check: ASE read %d frames of %d + %d particles from %s (%s); positions%s and the cell %g x %g x 1 "
          "(periodic along x) equal the HDF5 file" % (len(images), n, nbed, text_path, fmt,
                                                       ", velocities (velo and ASE's get_velocities), masses, radii, angular velocities, ids, times" if fmt == "extxyz" else "",
                                                       length, hi - lo))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] not in ("extxyz", "lammps-dump"):
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(*sys.argv[1:]))
