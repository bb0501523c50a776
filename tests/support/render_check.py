#!/usr/bin/python3
"""Checks the PNG frames that `scripts/tools/render RUN.h5 --png DIR` wrote against the run's file.

    render_check.py DIR RUN.h5

For each picture listed in DIR/frames.json (written with the frames: the axes' pixel box and the
data window they show), the discs of that frame (h5py) are rasterised at the pixel centres - each
flowing disc also one period away, as the periodic seam wraps - and compared with the picture:
  - the non-background (not white) pixels inside the axes agree with the rasterised discs at
    >= 99% of the pixels farther than 1.5 px from a disc's edge (antialiasing and cluster rims are
    there), and their fraction is within -5% .. +15% of the discs' area fraction;
  - the pixel at a disc's centre has the colour map's colour of that disc's speed (flowing discs)
    or the bed's grey, for >= 90% of the discs (the corner text box is left out);
  - with /observables/clusters, near-black rims are there exactly when the frame's cluster frame
    has members.
Exit 0 and one summary line per picture when all holds, 1 otherwise.
"""

import json
import os
import sys


def main(folder, run_path):
    import h5py
    import numpy as np
    from PIL import Image
    import matplotlib
    matplotlib.use("Agg")
    cmap = matplotlib.colormaps["viridis"] if hasattr(matplotlib, "colormaps") else matplotlib.cm.get_cmap("viridis")

    manifest = json.load(open(os.path.join(folder, "frames.json")))
    f = h5py.File(run_path, "r")
    rad = f["particles/flow/radius"][()]
    bed, brad = f["particles/bed/position"][()], f["particles/bed/radius"][()]
    length = float(f["parameters"].attrs["chute_length_m"])
    has_clusters = "observables/clusters/cluster_id" in f
    x0p, y0p, x1p, y1p = manifest["axes_px"]
    (xm0, xm1), (ym0, ym1) = manifest["x_m"], manifest["y_m"]
    vmax = manifest["vmax_m_s"]
    problems, lines = [], []

    def to_px(x, y):  # data -> pixel coordinates from the top left
        return x0p + (x - xm0) / (xm1 - xm0) * (x1p - x0p), y0p + (ym1 - y) / (ym1 - ym0) * (y1p - y0p)

    for entry in manifest["frames"]:
        k = entry["frame"]
        img = np.asarray(Image.open(os.path.join(folder, entry["file"])).convert("RGB")).astype(int)
        if img.shape[:2] != (manifest["height"], manifest["width"]):
            problems.append("%s: %s pixels, the manifest says %d x %d" % (entry["file"], img.shape, manifest["width"], manifest["height"]))
            continue
        pos = f["particles/flow/position/value"][k]
        vel = f["particles/flow/velocity/value"][k]
        speed = np.hypot(vel[:, 0], vel[:, 1])
        ghost_x = np.where(pos[:, 0] > 0.5 * length, pos[:, 0] - length, pos[:, 0] + length)
        cx = np.concatenate([pos[:, 0], ghost_x, bed[:, 0], np.where(bed[:, 0] > 0.5 * length, bed[:, 0] - length, bed[:, 0] + length)])
        cy = np.concatenate([pos[:, 1], pos[:, 1], bed[:, 1], bed[:, 1]])
        cr = np.concatenate([rad, rad, brad, brad])
        # Inside the axes, 3 pixels off the frame lines, without the corner text box.
        ix0, iy0, ix1, iy1 = int(np.ceil(x0p)) + 3, int(np.ceil(y0p)) + 3, int(np.floor(x1p)) - 3, int(np.floor(y1p)) - 3
        inside = np.zeros(img.shape[:2], bool)
        inside[iy0:iy1, ix0:ix1] = True
        tx0, ty0, tx1, ty1 = entry["text_box_px"]
        inside[max(int(ty0) - 2, 0):int(ty1) + 3, max(int(tx0) - 2, 0):int(tx1) + 3] = False
        # The discs rasterised at the pixel centres; a pixel within 1.5 px of a disc's edge (antialiased)
        # or of a cluster rim may go either way, every other pixel is decided.
        expected = np.zeros(img.shape[:2], bool)
        core = np.zeros(img.shape[:2], bool)
        near = np.zeros(img.shape[:2], bool)
        scale = (x1p - x0p) / (xm1 - xm0)  # pixels per metre (the same along y: equal aspect)
        px, py = to_px(cx, cy)
        for X, Y, R in zip(px, py, cr * scale):
            a, b = int(max(np.floor(X - R - 3), 0)), int(min(np.ceil(X + R + 3) + 1, img.shape[1]))
            c, d = int(max(np.floor(Y - R - 3), 0)), int(min(np.ceil(Y + R + 3) + 1, img.shape[0]))
            if a >= b or c >= d:
                continue
            gx, gy = np.meshgrid(np.arange(a, b) + 0.5, np.arange(c, d) + 0.5)
            r2 = (gx - X) ** 2 + (gy - Y) ** 2
            expected[c:d, a:b] |= r2 <= R * R
            core[c:d, a:b] |= r2 <= max(R - 1.5, 0) ** 2
            near[c:d, a:b] |= r2 <= (R + 2.0) ** 2
        decided = inside & (core | ~near)
        drawn = (img < 250).any(axis=2)
        agree = np.mean(drawn[decided] == expected[decided])
        fraction, want = np.mean(drawn[inside]), np.mean(expected[inside])
        if agree < 0.99:
            problems.append("%s: the picture agrees with the discs of frame %d at %.2f%% of the pixels away from "
                            "disc edges" % (entry["file"], k, 100 * agree))
        if not (0.95 * want <= fraction <= 1.15 * want):
            problems.append("%s: %.3f of the axes drawn, the discs cover %.3f" % (entry["file"], fraction, want))
        # Colours at the disc centres.
        ok = total = 0
        colours = np.round(255 * np.asarray(cmap(np.clip(speed / vmax, 0, 1)))[:, :3]).astype(int)
        for i, (X, Y) in enumerate(zip(*to_px(pos[:, 0], pos[:, 1]))):
            xi, yi = int(X), int(Y)
            if not inside[yi, xi] if 0 <= yi < img.shape[0] and 0 <= xi < img.shape[1] else True:
                continue
            total += 1
            ok += np.max(np.abs(img[yi, xi] - colours[i])) <= 6
        bed_ok = bed_total = 0
        for X, Y in zip(*to_px(bed[:, 0], bed[:, 1])):
            xi, yi = int(X), int(Y)
            if 0 <= yi < img.shape[0] and 0 <= xi < img.shape[1] and inside[yi, xi]:
                bed_total += 1
                bed_ok += np.max(np.abs(img[yi, xi] - np.array(manifest["bed_rgb"]))) <= 6
        if total == 0 or ok < 0.9 * total:
            problems.append("%s: %d of %d disc centres have their speed's colour" % (entry["file"], ok, total))
        if bed_total and bed_ok < 0.9 * bed_total:
            problems.append("%s: %d of %d bed disc centres are grey" % (entry["file"], bed_ok, bed_total))
        rims = int(np.sum((img < 40).all(axis=2) & inside))
        members = 0
        if has_clusters:
            steps = f["observables/clusters/step"][()]
            c = int(np.searchsorted(steps, entry["step"], side="right")) - 1
            members = int(np.sum(f["observables/clusters/cluster_id"][c] >= 0)) if c >= 0 else 0
            if (members > 0) != (rims > 0):
                problems.append("%s: %d near-black rim pixels with %d cluster members" % (entry["file"], rims, members))
        lines.append("%s (frame %d, t = %g s): %.1f%% of the axes drawn (discs cover %.1f%%), %.2f%% of the pixels away from edges agree, "
                     "%d/%d disc centres in their speed's colour, %d/%d bed centres grey%s"
                     % (entry["file"], k, entry["time_s"], 100 * fraction, 100 * want, 100 * agree, ok, total, bed_ok, bed_total,
                        ", %d cluster members, %d rim pixels" % (members, rims) if has_clusters else ""))
    for p in problems:
        print("render_check: " + p, file=sys.stderr)
    for line in lines:
        print("render_check: " + line)
    return 1 if problems or not lines else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
