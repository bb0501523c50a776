"""Opens a run's XDMF sidecar with ParaView's own Xdmf3 reader (run with pvpython; python3-paraview)
and compares what it reads with values given on the command line (the test reads them with
h5py, which ParaView's Python does not have).

    pvpython --force-offscreen-rendering paraview_check.py RUN.xdmf FRAMES N NBED T_LAST X0 Y0 VX0

Checks: FRAMES time steps ending at T_LAST; at the last one a flow piece of N points and cells with
the arrays velocity, speed, angular_velocity, radius, disc_id, image_x (and a bed piece of NBED
points with radius, bed_id); disc 0 at (X0, Y0, 0) with velocity x component VX0. Exit 0 and a
summary line when all match, 1 otherwise.
"""

import sys

from paraview.simple import Xdmf3ReaderS
from vtkmodules.util.numpy_support import vtk_to_numpy


def leaves(d):
    if d is None:
        return []
    if d.IsA("vtkMultiBlockDataSet"):
        return [x for b in range(d.GetNumberOfBlocks()) for x in leaves(d.GetBlock(b))]
    if d.IsA("vtkMultiPieceDataSet"):
        return [x for b in range(d.GetNumberOfPieces()) for x in leaves(d.GetPiece(b))]
    return [d]


def main(path, frames, n, nbed, t_last, x0, y0, vx0):
    problems = []
    reader = Xdmf3ReaderS(FileName=[path])
    times = list(reader.TimestepValues or [])
    if len(times) != frames or abs(times[-1] - t_last) > 1e-12 * max(1.0, abs(t_last)):
        problems.append("%d time steps ending at %s, expected %d ending at %r" % (len(times), times[-1:] or None, frames, t_last))
    reader.UpdatePipeline(times[-1] if times else None)
    pieces = leaves(reader.GetClientSideObject().GetOutputDataObject(0))
    by_size = {p.GetNumberOfPoints(): p for p in pieces}
    flow, bed = by_size.get(n), by_size.get(nbed)
    arrays = lambda p: sorted(p.GetPointData().GetArrayName(i) for i in range(p.GetPointData().GetNumberOfArrays()))
    if flow is None:
        problems.append("no piece of %d points: pieces of %s" % (n, [p.GetNumberOfPoints() for p in pieces]))
    else:
        want = ["angular_velocity", "disc_id", "image_x", "radius", "speed", "velocity"]
        if not set(want) <= set(arrays(flow)):
            problems.append("flow arrays %s, expected %s" % (arrays(flow), want))
        if flow.GetNumberOfCells() != n:
            problems.append("flow: %d cells (vertices) for %d points" % (flow.GetNumberOfCells(), n))
        p0 = vtk_to_numpy(flow.GetPoints().GetData())[0]
        if list(p0) != [x0, y0, 0.0]:
            problems.append("disc 0 at %s, expected (%r, %r, 0)" % (list(p0), x0, y0))
        v = flow.GetPointData().GetArray("velocity")
        if v is None or v.GetValue(0) != vx0:
            problems.append("disc 0 velocity x %r, expected %r" % (None if v is None else v.GetValue(0), vx0))
    if nbed and (bed is None or not {"radius", "bed_id"} <= set(arrays(bed))):
        problems.append("no bed piece of %d points with radius and bed_id" % nbed)
    for p in problems:
        print("paraview_check: " + p, file=sys.stderr)
    if problems:
        return 1
    print("paraview_check: ParaView's Xdmf3ReaderS read %d time steps (last t = %g s): %d flow points with %s, %d bed points"
          % (len(times), times[-1], n, ", ".join(arrays(flow)), nbed))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 9:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    a = sys.argv[1:]
    sys.exit(main(a[0], int(a[1]), int(a[2]), int(a[3]), float(a[4]), float(a[5]), float(a[6]), float(a[7])))
