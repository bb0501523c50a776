#!/usr/bin/python3
"""Opens a run's XDMF sidecar with libxdmf3 (Debian's python3-xdmf: XdmfReader resolves the HDF5
references itself) and compares what it reads with the run's file read by h5py.

    xdmf_check.py RUN.xdmf RUN.h5

Checks: the flow and bed collections, one flow grid per complete frame of RUN.h5 (frames whose
every trajectory dataset holds the row and wrote its chunk), each grid's time, the number of
points, and for three frames and five discs the position, velocity, radius, angular velocity,
speed (float32 of |v|), disc id, image count and, when the run tracked clusters, the cluster id of
the newest cluster frame at or before the frame; the bed's points and radii.

Exit 0 when everything matches (one summary line on stdout), 1 on a mismatch (each on stderr),
3 when python3-xdmf cannot be imported although Debian has it (install it: scripts/install-deps.sh),
77 when this Debian has no python3-xdmf at all.
"""

import math
import os
import re
import subprocess
import sys
import types
import importlib

from run_files import complete_frames

XDMF_DIR = "/usr/lib/python3/dist-packages/xdmf"


def import_xdmf():
    """Debian 12's python3-xdmf (3.0+git20190531-11) cannot be imported as packaged: its SWIG
    modules are named __Xdmf/__XdmfCore, which Python mangles inside the class bodies of the
    generated Xdmf.py, and __Xdmf.so refers to C casts (XdmfGridCast, ...) that libXdmf.so.3 does
    not export. The library itself works: load the extension modules lazily bound (the missing
    casts are never called) and run the generated wrappers with the extension under a name that
    is not mangled. The XML parsing and the HDF5 reads remain libxdmf3's own."""
    try:
        sys.path.insert(0, XDMF_DIR)
        flags = sys.getdlopenflags()
        sys.setdlopenflags(os.RTLD_LAZY | os.RTLD_GLOBAL)
        try:
            for name in ("XdmfCore", "Xdmf"):
                ext = importlib.import_module("__" + name)
                path = os.path.join(XDMF_DIR, name + ".py")
                with open(path) as f:
                    src = f.read()
                src = re.sub(r"^(\s*)(from \. )?import __%s$" % name, r"\1pass", src, flags=re.M)
                src = re.sub(r"\b__%s\b" % name, "_%s_ext" % name, src)
                module = types.ModuleType(name)
                module.__file__ = path
                module.__dict__["_%s_ext" % name] = ext
                module.__dict__["_" + name] = ext
                sys.modules[name] = module
                exec(compile(src, path, "exec"), module.__dict__)
        finally:
            sys.setdlopenflags(flags)
        return sys.modules["Xdmf"]
    except Exception as e:  # not installed, or a packaging that this shim does not know
        policy = subprocess.run(["apt-cache", "policy", "python3-xdmf"], capture_output=True, text=True).stdout
        if "Candidate: (none)" in policy or not policy.strip():
            print("python3-xdmf is not available on this system (apt-cache policy: none): %s" % e, file=sys.stderr)
            sys.exit(77)
        print("python3-xdmf cannot be imported (%s: %s): install it with scripts/install-deps.sh "
              "(apt-get install python3-xdmf)" % (type(e).__name__, e), file=sys.stderr)
        sys.exit(3)


def main(xdmf_path, run_path):
    import h5py
    import numpy as np
    Xdmf = import_xdmf()
    problems = []

    def expect(ok, what):
        if not ok:
            problems.append(what)

    f = h5py.File(run_path, "r")
    frames = complete_frames(f)
    n = f["particles/flow/position/value"].shape[1]
    nbed = f["particles/bed/position"].shape[0]
    domain = Xdmf.XdmfReader.New().read(xdmf_path)
    names = [domain.getGridCollection(i).getName() for i in range(domain.getNumberGridCollections())]
    expect(names == (["flow", "bed"] if nbed else ["flow"]), "collections %s" % names)
    flow = domain.getGridCollection(0)
    expect(flow.getType() == Xdmf.XdmfGridCollectionType.Temporal(), "flow is not a temporal collection")
    expect(flow.getNumberUnstructuredGrids() == frames,
           "flow has %d grids, the file %d complete frames" % (flow.getNumberUnstructuredGrids(), frames))
    times = f["particles/flow/position/time"][:frames]
    for k in range(min(frames, flow.getNumberUnstructuredGrids())):
        t = flow.getUnstructuredGrid(k).getTime().getValue()
        if t != times[k]:
            problems.append("frame %d: time %r, the file %r" % (k, t, times[k]))
            break
    has_clusters = "observables/clusters/cluster_id" in f
    cluster_steps = f["observables/clusters/step"][()] if has_clusters else None
    steps = f["particles/flow/position/step"][:frames]
    discs = sorted(set([0, 1, n // 2, n - 2, n - 1]))
    checked = 0
    for k in sorted(set([0, frames // 2, frames - 1])):
        g = flow.getUnstructuredGrid(k)
        geo = g.getGeometry()
        geo.read()
        expect(geo.getType() == Xdmf.XdmfGeometryType.XY(), "frame %d: geometry %s" % (k, geo.getType().getName()))
        expect(geo.getNumberPoints() == n, "frame %d: %d points for %d discs" % (k, geo.getNumberPoints(), n))
        top = g.getTopology()
        top.read()
        expect(top.getNumberElements() == n, "frame %d: %d polyvertex elements" % (k, top.getNumberElements()))
        attrs = {}
        for a in range(g.getNumberAttributes()):
            at = g.getAttribute(a)
            at.read()
            attrs[at.getName()] = at
        want = {"velocity", "speed", "angular_velocity", "radius", "disc_id", "image_x"} | ({"cluster_id"} if has_clusters else set())
        expect(set(attrs) == want, "frame %d: attributes %s, expected %s" % (k, sorted(attrs), sorted(want)))
        pos = f["particles/flow/position/value"][k]
        vel = f["particles/flow/velocity/value"][k]
        om = f["particles/flow/angular_velocity/value"][k]
        img = f["particles/flow/image/value"][k]
        rad = f["particles/flow/radius"][()]
        for i in discs:
            got = (geo.getValueAsFloat64(2 * i), geo.getValueAsFloat64(2 * i + 1))
            expect(got == (pos[i, 0], pos[i, 1]), "frame %d disc %d: position %s, the file %s" % (k, i, got, pos[i]))
            if "velocity" in attrs:
                v = attrs["velocity"]
                got = (v.getValueAsFloat64(2 * i), v.getValueAsFloat64(2 * i + 1))
                expect(got == (vel[i, 0], vel[i, 1]), "frame %d disc %d: velocity %s, the file %s" % (k, i, got, vel[i]))
            for name, value in (("radius", rad[i]), ("angular_velocity", om[i]), ("disc_id", i), ("image_x", img[i, 0])):
                if name in attrs:
                    got = attrs[name].getValueAsFloat64(i)
                    expect(got == value, "frame %d disc %d: %s %r, the file %r" % (k, i, name, got, value))
            if "speed" in attrs:
                got = attrs["speed"].getValueAsFloat64(i)
                expect(got == float(np.float32(math.hypot(vel[i, 0], vel[i, 1]))),
                       "frame %d disc %d: speed %r, |v| = %r" % (k, i, got, math.hypot(vel[i, 0], vel[i, 1])))
            if has_clusters and "cluster_id" in attrs:
                c = int(np.searchsorted(cluster_steps, steps[k], side="right")) - 1
                want_id = f["observables/clusters/cluster_id"][c, i]
                got = attrs["cluster_id"].getValueAsFloat64(i)
                expect(got == want_id, "frame %d disc %d: cluster_id %r, cluster frame %d of the file %r" % (k, i, got, c, want_id))
            checked += 1
    if nbed:
        bed = domain.getGridCollection(1)
        expect(bed.getNumberUnstructuredGrids() == frames, "bed has %d grids" % bed.getNumberUnstructuredGrids())
        g = bed.getUnstructuredGrid(bed.getNumberUnstructuredGrids() - 1)
        geo = g.getGeometry()
        geo.read()
        expect(geo.getNumberPoints() == nbed, "bed: %d points for %d discs" % (geo.getNumberPoints(), nbed))
        bpos = f["particles/bed/position"][()]
        brad = f["particles/bed/radius"][()]
        r = g.getAttribute("radius")
        r.read()
        for j in sorted(set([0, nbed // 2, nbed - 1])):
            got = (geo.getValueAsFloat64(2 * j), geo.getValueAsFloat64(2 * j + 1))
            expect(got == (bpos[j, 0], bpos[j, 1]), "bed disc %d: position %s, the file %s" % (j, got, bpos[j]))
            expect(r.getValueAsFloat64(j) == brad[j], "bed disc %d: radius %r" % (j, r.getValueAsFloat64(j)))
    for p in problems:
        print("xdmf_check: " + p, file=sys.stderr)
    if problems:
        return 1
    print("xdmf_check: libxdmf3 read %d frames (t = %g .. %g s) of %d points and %d bed points; positions, "
          "velocities, radii, angular velocities, speeds, ids%s equal the HDF5 file for %d frame-disc pairs"
          % (frames, times[0], times[-1], n, nbed, " and cluster ids" if has_clusters else "", checked))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
