"""What the test helpers read from a chute-sim run's file the way its readers must: the complete
trajectory frames (h5py)."""


def complete_frames(f):
    """The frames every trajectory dataset of the open run file `f` holds, whose chunks were written
    (an unwritten chunk reads as zeros: a run killed between a frame's extent and its data) and
    whose steps increase - as src/io/frame_export.cpp and scripts/tools/render.py count them."""
    names = ["particles/flow/%s/value" % n for n in ("position", "velocity", "angular_velocity", "image")]
    rows = min([f[n].shape[0] for n in names] + [f["particles/flow/position/step"].shape[0],
                                                  f["particles/flow/position/time"].shape[0]])

    def written(ds, k):
        coords = [k] + [0] * (ds.ndim - 1)
        for o in range(0, ds.shape[1], ds.chunks[1]):
            coords[1] = o
            if ds.id.get_chunk_info_by_coord(tuple(coords)).size == 0:
                return False
        return True

    while rows > 0 and not all(written(f[n], rows - 1) for n in names):
        rows -= 1
    steps = f["particles/flow/position/step"][:rows]
    for k in range(1, rows):
        if not steps[k] > steps[k - 1]:
            return k
    return rows
