"""One picture of a run's XDMF sidecar drawn by ParaView: discs at their true radius, coloured by an
array, at one simulated time. Run by scripts/tools/paraview-snapshot (pvpython, under xvfb-run
where there is no display: Debian's ParaView has no offscreen renderer).

    paraview-snapshot RUN.xdmf --time T -o PICTURE.png [--color speed] [--width 900] [--height 500]

Exit codes: 0 written; 1 usage; 4 the sidecar cannot be read, or the output cannot be written
(it is the sidecar itself or exists and is not a regular file; a full disk); nothing is left of
a picture that failed.
"""
import argparse
import os
import sys
import types

from render import EXIT_IO, EXIT_OK, EXIT_USAGE, Failure, refuse_unsafe_output, written_in_place


class Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, "paraview-snapshot: %s\n" % message)


def parse(argv):
    p = Parser(prog="paraview-snapshot", description=__doc__.split("\n\n")[0])
    p.add_argument("xdmf", help="a run's sidecar, RUN.xdmf (chute-sim run writes it; chute-sim export --xdmf too)")
    p.add_argument("--time", type=float, required=True, help="simulated time in s (the nearest frame at or before it)")
    p.add_argument("-o", "--output", required=True, help="the picture (.png)")
    p.add_argument("--color", default="speed", help="the array the flow discs are coloured by (default speed; "
                                                   "velocity, angular_velocity, cluster_id, disc_id, radius)")
    p.add_argument("--width", type=int, default=900)
    p.add_argument("--height", type=int, default=500)
    a = p.parse_args(argv)
    if not a.output.endswith(".png"):
        p.error("-o %s: the picture needs a .png name" % a.output)
    if a.width < 16 or a.height < 16:
        p.error("--width and --height: at least 16 pixels")
    return a


def main(argv):
    a = parse(argv)
    if not os.path.isfile(a.xdmf):
        sys.stderr.write("paraview-snapshot: %s: no such file (chute-sim run writes RUN.xdmf beside RUN.h5)\n" % a.xdmf)
        return EXIT_IO
    try:
        refuse_unsafe_output(a.output, types.SimpleNamespace(path=a.xdmf, stat=os.stat(a.xdmf)), "-o")
    except Failure as failure:
        sys.stderr.write("paraview-snapshot: %s\n" % failure)
        return failure.code
    from paraview.simple import (ColorBy, GetActiveViewOrCreate, ResetCamera, SaveScreenshot, Show,
                                 Xdmf3ReaderS)
    run = Xdmf3ReaderS(FileName=[os.path.abspath(a.xdmf)])
    times = list(run.TimestepValues) if run.TimestepValues else [0.0]
    earlier = [t for t in times if t <= a.time + 1e-12]
    time = earlier[-1] if earlier else times[0]
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [a.width, a.height]
    view.ViewTime = time
    discs = Show(run, view)
    discs.SetRepresentationType("Point Gaussian")
    discs.ShaderPreset = "Plain circle"
    discs.ScaleByArray = 1
    discs.SetScaleArray = ["POINTS", "radius"]
    discs.GaussianRadius = 1.0
    discs.ScaleTransferFunction.Points = [0, 0, 0.5, 0, 1e9, 1e9, 0.5, 0]   # the radius as it is
    ColorBy(discs, ("POINTS", a.color))
    discs.SetScalarBarVisibility(view, True)
    view.InteractionMode = "2D"
    ResetCamera(view)

    def save(temporary):
        SaveScreenshot(temporary, view, ImageResolution=[a.width, a.height])
        if not os.path.isfile(temporary) or os.path.getsize(temporary) == 0:
            raise OSError("ParaView wrote no picture")

    try:
        written_in_place(a.output, save)
    except Failure as failure:
        sys.stderr.write("paraview-snapshot: %s\n" % failure)
        return failure.code
    print("wrote %s: t = %g s (%d x %d px, coloured by %s)" % (a.output, time, a.width, a.height, a.color))
    return EXIT_OK


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # ParaView's teardown of its render window under Xvfb fails (GLXBadContext) after the picture
    # is written, and would turn a success into exit 1: the process ends here instead.
    os._exit(code)
