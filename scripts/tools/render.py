#!/usr/bin/python3
"""Render a chute-sim run: a movie, PNG frames or one snapshot (docs/guide/viewing.md).

    scripts/tools/render RUN.h5 -o flow.mp4          # every frame, MP4 through ffmpeg
    scripts/tools/render RUN.h5 --png DIR            # every frame as DIR/frame_00000.png ... and
                                                     # DIR/frames.json (each file's frame, step, time)
    scripts/tools/render RUN.h5 --frame 90 -o t90.png  # the frame nearest t = 90 s

Discs are drawn to scale (circles of their true radius in data coordinates), coloured by speed
|v| in m/s, the bed discs grey; with /observables/clusters a black rim marks the members of a
cluster (the newest cluster frame at or before the frame). Positions are stored wrapped into
[0, L): a disc across the periodic seam is drawn on both sides. The simulated time and the
angle are in the top left corner. One frame is read at a time (h5py): memory does not grow with
the trajectory.

Every picture and movie is written under a temporary name and renamed when complete; --png DIR
ends holding exactly this render's frames and frames.json. An output that is the run itself (a
hard link or a symlink to it too) or is not a regular file (a device, a FIFO, a directory) is
refused and left as it is.

Exit codes: 0 ok, 1 usage (or a run without trajectory frames), 2 not a chute-sim run (or a
dataset missing), 4 I/O (not HDF5, damaged, an output refused, a write failed, ffmpeg failed),
5 interrupted, 70 internal.
"""

import argparse
import json
import math
import os
import re
import shutil
import stat
import subprocess
import sys
import time

EXIT_OK, EXIT_USAGE, EXIT_NOT_A_RUN, EXIT_IO, EXIT_INTERRUPTED, EXIT_INTERNAL = 0, 1, 2, 4, 5, 70
FRAME_NAME = re.compile(r"frame_\d{5}\.png")
MANIFEST = "frames.json"


class Failure(Exception):
    """A message for the user and the exit code that goes with it."""

    def __init__(self, code, message):
        super().__init__(message)
        self.code = code


class Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors are exit 1, as in chute-sim itself
        self.print_usage(sys.stderr)
        raise Failure(EXIT_USAGE, message)


def parse_args(argv):
    p = Parser(prog="render", description=__doc__.split("\n\n")[0],
               formatter_class=argparse.RawDescriptionHelpFormatter,
               epilog="Exit codes: 0 ok, 1 usage or no trajectory frames, 2 not a chute-sim run or a dataset "
                      "missing, 4 I/O (unreadable, an output refused, a write failed), 5 interrupted.")
    p.add_argument("run", help="a chute-sim output (HDF5)")
    p.add_argument("-o", "--output", help="the movie (.mp4), or with --frame the picture (.png)")
    p.add_argument("--png", metavar="DIR", help="write every frame as DIR/frame_NNNNN.png")
    p.add_argument("--frame", type=float, metavar="T", help="one snapshot: the frame nearest simulated time T (s)")
    p.add_argument("--every", type=int, default=1, metavar="K", help="every K-th frame only (default 1)")
    p.add_argument("--fps", type=float, default=25.0, help="frames per second of the movie (default 25)")
    p.add_argument("--width", type=int, default=1280, help="picture width in pixels (default 1280)")
    p.add_argument("--vmax", type=float, help="top of the speed colour scale in m/s (default: the median over up to "
                   "40 frames spread over the run of each frame's 99th percentile of the speeds)")
    p.add_argument("--ymax", type=float, help="top of the picture in m (default: the median over up to 40 of the frames drawn "
                   "of each frame's highest disc top, with a margin; a taller start is cut)")
    p.add_argument("--palette", action="store_true", help="PNG pictures in 256 colours (about a third of the size; "
                   "for a picture to publish, e.g. docs/figures/look-at-a-run.png)")
    p.add_argument("--ffmpeg", default=shutil.which("ffmpeg"), help="the ffmpeg binary (default: ffmpeg on PATH)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    a = p.parse_args(argv)
    if a.frame is None and a.png is None and a.output is None:
        p.error("say what to write: -o MOVIE.mp4, --png DIR, or --frame T -o PICTURE.png")
    if a.frame is not None and a.png is not None:
        p.error("--frame writes one picture (-o); --png writes every frame: give one of them")
    if a.frame is None and a.png is None and not a.output.lower().endswith((".mp4", ".mkv", ".mov", ".webm")):
        p.error("-o %s: a movie needs a .mp4 name (or give --frame T for one picture, --png DIR for frames)" % a.output)
    if a.frame is not None and a.output is not None and not a.output.lower().endswith(".png"):
        p.error("--frame writes a PNG picture: -o %s should end in .png" % a.output)
    if a.every < 1 or a.fps <= 0 or a.width < 200 or (a.vmax is not None and a.vmax <= 0):
        p.error("--every >= 1, --fps > 0, --width >= 200 and --vmax > 0, please")
    return a


# ----- the run's file ---------------------------------------------------------------------------

POSITION = "particles/flow/position/value"
VELOCITY = "particles/flow/velocity/value"
STEPS = "particles/flow/position/step"
TIMES = "particles/flow/position/time"
CLUSTER_IDS = "observables/clusters/cluster_id"
CLUSTER_STEPS = "observables/clusters/step"


def row_written(ds, k):
    """Whether every chunk of row k of a chunked dataset reached the file (an unwritten chunk reads as
    zeros: a run killed between a frame's extent and its data)."""
    if ds.chunks is None:
        return True
    try:
        coords = [k] + [0] * (ds.ndim - 1)

        def visit(dim):
            if dim == ds.ndim:
                return ds.id.get_chunk_info_by_coord(tuple(coords)).size > 0
            for o in range(0, ds.shape[dim], ds.chunks[dim]):
                coords[dim] = o
                if not visit(dim + 1):
                    return False
            return True

        return visit(1)
    except (AttributeError, RuntimeError):  # an h5py or HDF5 without chunk queries: trust the extent
        return True


def written_rows(ds):
    """Rows of a dataset that lie in chunks the file holds: a series resized past its data claims rows
    that read as zeros, 10**9 of them in a file that lies. Row blocks are visited from the first only
    until every stored chunk is found, never the unwritten rows one by one."""
    if ds.chunks is None or ds.shape[0] == 0:
        return ds.shape[0]
    try:
        stored = ds.id.get_num_chunks()
        coords = [0] * ds.ndim

        def count(dim):
            if dim == ds.ndim:
                return 1 if ds.id.get_chunk_info_by_coord(tuple(coords)).size > 0 else 0
            found = 0
            for o in range(0, ds.shape[dim], ds.chunks[dim]):
                coords[dim] = o
                found += count(dim + 1)
            return found

        found = empty = written = 0
        for first in range(0, ds.shape[0], ds.chunks[0]):
            if found >= stored or empty > stored + 1024:
                break
            coords[0] = first
            in_block = count(1)
            found += in_block
            empty += in_block == 0
            written = min(ds.shape[0], first + ds.chunks[0]) if in_block else written
        return written
    except (AttributeError, RuntimeError):  # an h5py or HDF5 without chunk queries: trust the extent
        return ds.shape[0]


def complete_rows(rows, datasets, steps):
    while rows > 0 and not all(row_written(d, rows - 1) for d in datasets):
        rows -= 1
    for k in range(1, rows):
        if not steps[k] > steps[k - 1]:
            return k
    return rows


class Run:
    """The parts of a run's file the picture needs, read a frame at a time."""

    def __init__(self, path):
        import h5py
        import numpy as np
        self.np = np
        self.path = path
        if not os.path.exists(path):
            raise Failure(EXIT_IO, "%s: no such file" % path)
        if not os.path.isfile(path):
            raise Failure(EXIT_IO, "%s: not a regular file" % path)
        try:
            if not h5py.is_hdf5(path):
                raise Failure(EXIT_IO, "%s: not an HDF5 file (or unreadable)" % path)
            self.f = h5py.File(path, "r")
            self.stat = os.stat(path)
        except OSError as e:
            raise Failure(EXIT_IO, "%s: cannot open it: %s" % (path, e))
        f = self.f
        if "parameters/run_status" not in f or "particles/flow" not in f:
            raise Failure(EXIT_NOT_A_RUN, "%s is not a chute-sim run (no /parameters/run_status or /particles/flow)" % path)
        for name in (POSITION, VELOCITY, STEPS, TIMES, "particles/flow/radius", "particles/bed/position",
                     "particles/bed/radius"):
            if name not in f or not isinstance(f[name], h5py.Dataset):
                raise Failure(EXIT_NOT_A_RUN, "%s has no dataset /%s (not a chute-sim run, or not a complete one)" % (path, name))
        self.pos, self.vel = f[POSITION], f[VELOCITY]
        n = self.pos.shape[1] if self.pos.ndim == 3 else -1
        if self.pos.ndim != 3 or self.pos.shape[2] != 2 or self.vel.shape[1:] != (n, 2):
            raise Failure(EXIT_NOT_A_RUN, "%s: /%s has shape %s and /%s %s, expected (frames, N, 2) both"
                          % (path, POSITION, self.pos.shape, VELOCITY, self.vel.shape))
        self.n = n
        try:
            self.radius = f["particles/flow/radius"][()]
            self.bed = f["particles/bed/position"][()]
            self.bed_radius = f["particles/bed/radius"][()]
            self.length = float(f["parameters"].attrs["chute_length_m"])
            self.angle = float(f["parameters"].attrs.get("angle_deg", float("nan")))
            self.status = f["parameters/run_status"].attrs.get("status", "")
            rows = min(written_rows(d) for d in (self.pos, self.vel, f[STEPS], f[TIMES]))
            steps = f[STEPS][:rows]
            rows = complete_rows(rows, [self.pos, self.vel], steps)
            self.steps, self.times = steps[:rows], f[TIMES][:rows]
        except KeyError as e:
            raise Failure(EXIT_NOT_A_RUN, "%s lacks %s (not a chute-sim run, or not a complete one)" % (path, e))
        except OSError as e:
            raise Failure(EXIT_IO, "%s: reading it failed: %s" % (path, e))
        if self.radius.shape != (n,):
            raise Failure(EXIT_NOT_A_RUN, "%s: /particles/flow/radius has shape %s for %d discs" % (path, self.radius.shape, n))
        self.frames = rows
        self.cluster_ids = None
        self.cluster_steps = np.zeros(0)
        if CLUSTER_IDS in f and CLUSTER_STEPS in f:
            ids = f[CLUSTER_IDS]
            if ids.ndim == 2 and ids.shape[1] == n:
                crows = min(written_rows(ids), written_rows(f[CLUSTER_STEPS]))
                csteps = f[CLUSTER_STEPS][:crows]
                crows = complete_rows(crows, [ids], csteps)
                self.cluster_ids, self.cluster_steps = ids, csteps[:crows]

    def frame(self, k):
        """Positions (N, 2) and velocities (N, 2) of frame k."""
        try:
            return self.pos[k], self.vel[k]
        except OSError as e:
            raise Failure(EXIT_IO, "%s: frame %d is unreadable (damaged? `chute-sim verify %s` lists every "
                          "damaged row): %s" % (self.path, k, self.path, e))

    def cluster_members(self, k):
        """Whether each disc belongs to a cluster in the newest cluster frame at or before frame k, and
        that frame's time; (None, None) without clusters or before the first cluster frame."""
        if self.cluster_ids is None:
            return None, None
        c = int(self.np.searchsorted(self.cluster_steps, self.steps[k], side="right")) - 1
        if c < 0:
            return None, None
        try:
            return self.cluster_ids[c] >= 0, self.cluster_steps[c]
        except OSError as e:
            raise Failure(EXIT_IO, "%s: cluster frame %d is unreadable: %s" % (self.path, c, e))


# ----- the outputs -------------------------------------------------------------------------------

KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def kind_of(st):
    return next((name for test, name in KINDS if test(st.st_mode)), "not a regular file")


def refuse_unsafe_output(path, run, option):
    """Failure (exit 4) when writing `path` would destroy what it names: the run being read (the same
    file: a hard link or a symlink to it too) or anything but a regular file. A missing path passes."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return
    except OSError as e:
        raise Failure(EXIT_IO, "output file %s: %s; choose another %s" % (path, e.strerror, option))
    if os.path.samestat(st, run.stat):
        same = "" if os.path.abspath(path) == os.path.abspath(run.path) else ", %s (the same file)" % run.path
        raise Failure(EXIT_IO, "output file %s is the run it reads%s; it is left as it is: choose another %s"
                      % (path, same, option))
    if not stat.S_ISREG(st.st_mode):
        raise Failure(EXIT_IO, "output file %s is %s, not a regular file; it is left as it is: choose another %s"
                      % (path, kind_of(st), option))


def write_failed(path, error):
    return Failure(EXIT_IO, "writing %s failed: %s; nothing of this render is left" % (path, error.strerror or error))


def written_in_place(path, write):
    """Calls write(temporary) for a temporary name beside `path` (with its extension, by which
    writers choose the format), then renames it to `path`; the temporary is removed on any failure."""
    folder, name = os.path.split(path)
    stem, extension = os.path.splitext(name)
    temporary = os.path.join(folder, ".%s.part-%d%s" % (stem, os.getpid(), extension))
    try:
        write(temporary)
        os.replace(temporary, path)
    except OSError as e:
        raise write_failed(path, e)
    finally:
        if os.path.lexists(temporary):
            os.remove(temporary)


def frame_set_in(folder, run):
    """The names of an earlier render's frames and manifest in `folder`, each checked by
    refuse_unsafe_output, since this render replaces or removes them all."""
    try:
        names = [n for n in os.listdir(folder) if FRAME_NAME.fullmatch(n) or n == MANIFEST]
    except FileNotFoundError:
        return []
    except OSError as e:
        raise Failure(EXIT_IO, "--png %s: cannot list it: %s" % (folder, e.strerror))
    for name in names:
        refuse_unsafe_output(os.path.join(folder, name), run, "--png DIR")
    return names


def png_folder_ready(folder, run):
    """Creates `folder` when missing (returns True then) and refuses one that is not a folder."""
    try:
        st = os.stat(folder)
    except FileNotFoundError:
        try:
            os.makedirs(folder)
        except OSError as e:
            raise Failure(EXIT_IO, "--png %s: cannot create it: %s" % (folder, e.strerror))
        return True
    if not stat.S_ISDIR(st.st_mode):
        what = "the run it reads" if os.path.samestat(st, run.stat) else ("a regular file" if stat.S_ISREG(st.st_mode) else kind_of(st))
        raise Failure(EXIT_IO, "--png %s is %s, not a folder; it is left as it is: choose another --png DIR" % (folder, what))
    return False


# ----- the picture ------------------------------------------------------------------------------

class Picture:
    """One figure, drawn once; each frame only moves the discs and the corner text (blitting)."""

    def __init__(self, run, frames, args):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import EllipseCollection
        np = run.np
        self.np, self.run, self.plt = np, run, plt
        L = run.length
        # The colour scale from up to 40 frames spread over the whole run (a snapshot is coloured as
        # the movie is), the picture's height from up to 40 of the frames drawn.
        def spread(ks):
            return sorted(set(ks[i] for i in np.linspace(0, len(ks) - 1, min(40, len(ks))).astype(int)))

        speeds, tops = [], []
        for k in spread(list(range(run.frames))):
            _, v = run.frame(k)
            s = np.hypot(v[:, 0], v[:, 1])[np.isfinite(v).all(axis=1)]
            if s.size:
                speeds.append(np.percentile(s, 99))
        for k in spread(frames):
            x, _ = run.frame(k)
            ok = np.isfinite(x[:, 1])
            tops.append(np.max((x[:, 1] + run.radius)[ok]) if ok.any() else 0.0)
        # The typical frame's fast discs set the top of the scale: a start that falls from a lattice is
        # faster than the flow that follows and would leave every later frame dark (it saturates instead).
        self.vmax = args.vmax or (float(np.median(speeds)) if speeds else 1.0) or 1.0
        bed_bottom = float(np.min(run.bed[:, 1] - run.bed_radius)) if len(run.bed_radius) else 0.0
        y0 = min(bed_bottom, 0.0)
        # The picture's top from the typical frame's highest disc top, as the colour scale: the
        # lattice a run starts from stands higher than the pile it settles into, and would leave the
        # top of every later frame empty (it is cut instead).
        top = float(np.median(tops)) if tops else 1.0
        y1 = args.ymax or max(top, y0 + 1e-9) * 1.04 + 0.02 * L
        self.extent = (y0, y1)

        # Pixels: fixed margins, the axes at the chute's aspect ratio (1 m is as long in x as in y),
        # the colour bar to the right; even sizes for H.264.
        width = args.width - args.width % 2
        left, right, bottom, top = 72, 118, 52, 14
        axes_w = width - left - right
        axes_h = max(axes_w * (y1 - y0) / L, 120.0)
        if axes_h > 3 * width:  # a disc thrown very high: cap the picture (its top is cut), keep the scale
            axes_h = 3 * width
            y1 = y0 + axes_h * L / axes_w
            self.extent = (y0, y1)
        height = int(math.ceil(axes_h)) + bottom + top
        height += height % 2
        dpi = 100.0
        self.fig = fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        ax = fig.add_axes([left / width, bottom / height, axes_w / width, axes_h / height])
        self.ax = ax
        ax.set_xlim(0, L)
        ax.set_ylim(y0, y1)
        ax.set_aspect("auto")
        ax.set_xlabel("x (m), periodic: the flow runs towards -x")
        ax.set_ylabel("height y (m)")
        self.cmap = plt.get_cmap("viridis")
        self.norm = matplotlib.colors.Normalize(0.0, self.vmax)
        sm = matplotlib.cm.ScalarMappable(norm=self.norm, cmap=self.cmap)
        cax = fig.add_axes([(left + axes_w + 14) / width, bottom / height, 16 / width, axes_h / height])
        fig.colorbar(sm, cax=cax, label="speed |v| (m/s)", extend="max")

        def ghosts(x):  # each disc once more, one period away on the nearer side: the seam wraps
            return np.where(x > 0.5 * L, x - L, x + L)

        if len(run.bed_radius):
            bx = np.concatenate([run.bed[:, 0], ghosts(run.bed[:, 0])])
            by = np.concatenate([run.bed[:, 1], run.bed[:, 1]])
            d = np.concatenate([run.bed_radius, run.bed_radius]) * 2
            ax.add_collection(EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=np.column_stack([bx, by]),
                                                offset_transform=ax.transData, facecolors="#a0a0a0", edgecolors="none"))
        d = np.concatenate([run.radius, run.radius]) * 2
        self.discs = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=np.zeros((2 * run.n, 2)),
                                       offset_transform=ax.transData, cmap=self.cmap, norm=self.norm,
                                       edgecolors="black", linewidths=0.0, animated=True)
        self.discs.set_array(np.zeros(2 * run.n))
        ax.add_collection(self.discs)
        self.text = ax.text(0.008, 0.975, "", transform=ax.transAxes, va="top", ha="left", fontsize=11, animated=True,
                            bbox=dict(boxstyle="round,pad=0.3", facecolor="white", alpha=0.8, edgecolor="none"))
        angle = "%g°" % run.angle if math.isfinite(run.angle) else "?"
        self.label = "t = %.2f s   \u03b1 = " + angle + "   (grey: bed" + (", black rim: in a cluster)" if run.cluster_ids is not None else ")")
        fig.canvas.draw()
        self.background = fig.canvas.copy_from_bbox(fig.bbox)
        self.size = fig.canvas.get_width_height()
        self.ghosts = ghosts
        # Where things are, in pixels from the top left (the manifest of --png; tests read it).
        self.layout = {"width": self.size[0], "height": self.size[1],
                       "axes_px": [left, top, left + axes_w, top + axes_h],  # x0, y0, x1, y1
                       "x_m": [0.0, L], "y_m": [y0, y1], "vmax_m_s": self.vmax, "colormap": "viridis",
                       "bed_rgb": [160, 160, 160]}

    def text_box_px(self):
        """The corner text's box (x0, y0, x1, y1) in pixels from the top left, as last drawn."""
        renderer = self.fig.canvas.get_renderer()
        b = self.text.get_bbox_patch().get_window_extent(renderer)
        h = self.size[1]
        return [float(b.x0), float(h - b.y1), float(b.x1), float(h - b.y0)]

    def draw(self, k):
        """Frame k drawn; returns its RGBA pixels (height, width, 4), a view of the canvas buffer."""
        np, run = self.np, self.run
        x, v = run.frame(k)
        speed = np.hypot(v[:, 0], v[:, 1])
        self.discs.set_offsets(np.column_stack([np.concatenate([x[:, 0], self.ghosts(x[:, 0])]),
                                                np.concatenate([x[:, 1], x[:, 1]])]))
        self.discs.set_array(np.concatenate([speed, speed]))
        members, _ = run.cluster_members(k)
        self.discs.set_linewidths(np.concatenate([members, members]) * 1.2 if members is not None else 0.0)
        self.text.set_text(self.label % run.times[k])
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        self.ax.draw_artist(self.discs)
        self.ax.draw_artist(self.text)
        return np.asarray(canvas.buffer_rgba())


def save_png(rgba, path, palette=False):
    from PIL import Image
    image = Image.fromarray(rgba).convert("RGB")
    if palette:  # 256 colours: about a third of the size, each colour within a few levels
        image.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(path, "PNG", optimize=True)
    else:
        image.save(path, "PNG", compress_level=3)


class Progress:
    """One line on stderr, rewritten: a bar, frames done, elapsed time."""
    shown = False  # a line is on stderr that a message must not continue

    def __init__(self, total, quiet):
        self.total, self.quiet, self.t0, self.last = total, quiet, time.monotonic(), 0.0

    def update(self, done):
        now = time.monotonic()
        every = 0.1 if sys.stderr.isatty() else 1.0  # a log file gets fewer rewrites
        if self.quiet or (now - self.last < every and done < self.total):
            return
        self.last = now
        width = 30
        full = int(width * done / max(self.total, 1))
        sys.stderr.write("\rrender [%s%s] %d/%d frames  %.1f s" % ("#" * full, "." * (width - full), done, self.total,
                                                                   now - self.t0))
        sys.stderr.flush()
        Progress.shown = True

    @staticmethod
    def end():
        if Progress.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()
        Progress.shown = False


def render_png_frames(run, pic, frames, folder, args, progress):
    """Every frame as folder/frame_NNNNN.png and the manifest, staged in a hidden folder inside it and
    moved into place when all are written; an earlier render's frames beyond this one's are removed."""
    created = png_folder_ready(folder, run)
    earlier = frame_set_in(folder, run)
    staging = os.path.join(folder, ".render-%d" % os.getpid())
    names = ["frame_%05d.png" % i for i in range(len(frames))]
    manifest = dict(pic.layout, source=os.path.abspath(args.run), frames=[])
    writing, done = staging, False
    try:
        os.mkdir(staging)
        for i, (k, name) in enumerate(zip(frames, names)):
            writing = os.path.join(folder, name)
            save_png(pic.draw(k), os.path.join(staging, name), args.palette)
            manifest["frames"].append({"file": name, "frame": k, "step": int(run.steps[k]), "time_s": float(run.times[k]),
                                       "text_box_px": pic.text_box_px()})
            progress.update(i + 1)
        writing = os.path.join(folder, MANIFEST)
        with open(os.path.join(staging, MANIFEST), "w") as out:
            json.dump(manifest, out, indent=1)
        for name in names:
            writing = os.path.join(folder, name)
            os.replace(os.path.join(staging, name), writing)
        for name in set(earlier) - set(names) - {MANIFEST}:
            writing = os.path.join(folder, name)
            os.remove(writing)
        writing = os.path.join(folder, MANIFEST)
        os.replace(os.path.join(staging, MANIFEST), writing)
        done = True
    except OSError as e:
        raise write_failed(writing, e)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        if created and not done:
            shutil.rmtree(folder, ignore_errors=True)


def render(args):
    run = Run(args.run)
    if run.frames == 0:
        raise Failure(EXIT_USAGE, "%s holds no complete trajectory frame (the scene's output.trajectory_interval was 0, "
                      "or the run stopped before its first flush): nothing to draw" % args.run)
    t = run.times
    if args.frame is not None:
        k = int(run.np.argmin(run.np.abs(t - args.frame)))
        spacing = float(t[1] - t[0]) if run.frames > 1 else 0.0
        if not (t[0] - 0.5 * spacing - 1e-9 <= args.frame <= t[-1] + 0.5 * spacing + 1e-9):
            raise Failure(EXIT_USAGE, "no frame at t = %g s: the frames run from %g to %g s" % (args.frame, t[0], t[-1]))
        frames = [k]
    else:
        frames = list(range(0, run.frames, args.every))
    out = args.output
    if args.frame is not None:
        out = out or os.path.splitext(os.path.basename(args.run))[0] + "-t%g.png" % t[frames[0]]
    if args.frame is not None or (args.png is None and args.ffmpeg_ok):
        refuse_unsafe_output(out, run, "-o")
    pic = Picture(run, frames, args)
    start = time.monotonic()
    if args.frame is not None:
        written_in_place(out, lambda temporary: save_png(pic.draw(frames[0]), temporary, args.palette))
        if not args.quiet:
            print("wrote %s: frame %d at t = %g s (%d x %d px)" % (out, frames[0], t[frames[0]], *pic.size))
        return EXIT_OK
    png_dir = args.png
    if png_dir is None and not args.ffmpeg_ok:
        png_dir = os.path.splitext(args.output)[0] + "-frames"
        sys.stderr.write("render: ffmpeg not found (%s; Debian: apt-get install ffmpeg): writing the frames as PNG "
                         "pictures to %s/ instead of %s\n" % (args.ffmpeg or "not on PATH", png_dir, args.output))
    progress = Progress(len(frames), args.quiet)
    if png_dir is not None:
        render_png_frames(run, pic, frames, png_dir, args, progress)
        progress.end()
        if not args.quiet:
            print("wrote %d frames to %s/ in %.1f s" % (len(frames), png_dir, time.monotonic() - start))
        return EXIT_OK
    w, h = pic.size
    tmp = args.output + ".part-%d%s" % (os.getpid(), os.path.splitext(args.output)[1])
    command = [args.ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba", "-s", "%dx%d" % (w, h),
               "-r", "%g" % args.fps, "-i", "-", "-an", "-c:v", "libx264", "-preset", "veryfast", "-crf", "23",
               "-pix_fmt", "yuv420p", "-movflags", "+faststart", ffmpeg_output(tmp)]
    ffmpeg = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        try:
            for i, k in enumerate(frames):
                ffmpeg.stdin.write(pic.draw(k).tobytes())
                progress.update(i + 1)
            ffmpeg.stdin.close()
        except BrokenPipeError:
            pass
        message = ffmpeg.stderr.read().decode(errors="replace").strip()
        if ffmpeg.wait() != 0:
            raise Failure(EXIT_IO, "ffmpeg failed writing %s (exit %d): %s; nothing of this render is left"
                          % (args.output, ffmpeg.returncode, "; ".join(message.splitlines()) or "no message"))
        try:
            os.replace(tmp, args.output)
        except OSError as e:
            raise write_failed(args.output, e)
    finally:
        if ffmpeg.poll() is None:
            ffmpeg.kill()
            ffmpeg.wait()
        if os.path.exists(tmp):
            os.remove(tmp)
    progress.end()
    if not args.quiet:
        elapsed = time.monotonic() - start
        print("wrote %s: %d frames (%d x %d px, %g fps) in %.1f s" % (args.output, len(frames), w, h, args.fps, elapsed))
    return EXIT_OK


def ffmpeg_output(path):
    """A file name as ffmpeg must get it: absolute, so that a name starting with '-' is never an
    option, and with the file: protocol, so that 'pipe:1' or 'rtmp://...' are names of files."""
    return "file:" + os.path.abspath(path)


def main(argv):
    try:
        args = parse_args(argv)
        args.ffmpeg_ok = bool(args.ffmpeg) and os.path.isfile(args.ffmpeg) and os.access(args.ffmpeg, os.X_OK)
        return render(args)
    except Failure as e:
        Progress.end()
        sys.stderr.write("render: %s\n" % e)
        return e.code
    except KeyboardInterrupt:
        Progress.end()
        sys.stderr.write("render: interrupted\n")
        return EXIT_INTERRUPTED
    except ImportError as e:
        sys.stderr.write("render: %s (it needs h5py, numpy and matplotlib: Debian python3-h5py python3-matplotlib, "
                         "run it with /usr/bin/python3)\n" % e)
        return EXIT_INTERNAL
    except Exception as e:  # never a traceback: say what happened, ask for a report
        Progress.end()
        sys.stderr.write("render: internal error (please report it): %s: %s\n" % (type(e).__name__, e))
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
