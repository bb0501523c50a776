"""scripts/tools/h5same on small files built with h5py: a true copy is identical (exit 0), and each
kind of difference (shape, dtype, byte order, one bit of a value, a NaN's payload, -0.0 against
+0.0, an attribute's value, a missing attribute, an extra dataset, an extra group, a string
against a number, a link against a dataset) exits 1 with a line naming the path; an exclude
leaves out only what it names, and a missing file or path exits 2. Each case runs the wrapper as
a user would, in a shell-free child process.

usage: /usr/bin/python3 tests/unit/test_h5same.py
"""
import os
import shutil
import subprocess
import sys
import tempfile

import h5py
import numpy as np

root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
H5SAME = os.path.join(root, "scripts", "tools", "h5same")

failures = []


def check(condition, what, detail=""):
    print(("ok   " if condition else "FAIL ") + what + (f"\n     {detail}" if detail and not condition else ""))
    if not condition:
        failures.append(what)


def build_run_like(path):
    """A file shaped like a run's: groups, a growing series, a string dataset, attributes of
    several kinds, a hard link and a soft link."""
    with h5py.File(path, "w") as f:
        f.attrs["created_utc"] = "2026-12-25T13:00:00Z"
        flow = f.create_group("particles/flow")
        flow.attrs["count"] = np.int32(3)
        pos = flow.create_dataset("position/value", data=np.arange(24, dtype="<f8").reshape(4, 3, 2),
                                  maxshape=(None, 3, 2), chunks=(1, 3, 2))
        pos.attrs["unit"] = "m"
        flow.create_dataset("position/step", data=np.arange(4, dtype="<i8"), maxshape=(None,))
        flow["velocity/step"] = flow["position/step"]  # a hard link, as the writer makes them
        flow.create_dataset("spin", data=np.array([0.0, 1.5, np.nan]))
        f.create_dataset("parameters/scene_yaml", data="chute:\n  angle_deg: 20\n", dtype=h5py.string_dtype())
        f["parameters"].attrs["dt_s"] = 1e-3
        f["parameters"].attrs["edges"] = np.array([25.0, 0.0])
        f["alias"] = h5py.SoftLink("/particles/flow/spin")


def h5same(a, b, *args):
    return subprocess.run([H5SAME, a, b, *args], capture_output=True, text=True)


def variant(base, folder, name, change):
    """A copy of `base` with `change(file)` applied."""
    path = os.path.join(folder, name + ".h5")
    shutil.copyfile(base, path)
    with h5py.File(path, "r+") as f:
        change(f)
    return path


def replace_dataset(f, path, data, **kwargs):
    del f[path]
    f.create_dataset(path, data=data, **kwargs)


def flip_bit(f, path, index, bit):
    values = f[path][()]
    raw = values.reshape(-1).view(np.uint64)
    raw[index] ^= np.uint64(1) << np.uint64(bit)
    f[path][...] = raw.view(np.float64).reshape(values.shape)


def nan_with_payload(payload):
    return np.array([0x7FF8000000000000 | payload], dtype=np.uint64).view(np.float64)[0]


def expect_different(base, folder, name, change, *needles):
    """Both orders of `base` and its changed copy exit 1 with lines holding every needle."""
    other = variant(base, folder, name, change)
    for first, second in ((base, other), (other, base)):
        r = h5same(first, second)
        check(r.returncode == 1 and all(n in r.stdout for n in needles),
              f"{name}: exit 1 naming {' and '.join(map(repr, needles))} ({os.path.basename(first)} first)",
              f"exit {r.returncode}; stdout {r.stdout!r}; stderr {r.stderr!r}")
        lines = r.stdout.splitlines()
        check(all(line.startswith("/") for line in lines), f"{name}: every line starts with the path", r.stdout)


with tempfile.TemporaryDirectory(prefix="h5same-") as folder:
    base = os.path.join(folder, "base.h5")
    build_run_like(base)
    copy = os.path.join(folder, "copy.h5")
    shutil.copyfile(base, copy)
    rebuilt = os.path.join(folder, "rebuilt.h5")
    build_run_like(rebuilt)

    r = h5same(base, copy)
    check(r.returncode == 0 and r.stdout == "", "a byte copy is identical (exit 0, nothing printed)", repr(r))
    r = h5same(base, rebuilt)
    check(r.returncode == 0, "the same file written twice is identical", repr(r))
    r = h5same(base, copy, "/particles", "/parameters/scene_yaml")
    check(r.returncode == 0, "named paths of a copy are identical", repr(r))

    # What h5diff misses: datasets of different lengths (213 frames against 1001) are "not comparable" to it.
    expect_different(base, folder, "shape",
                     lambda f: f["particles/flow/position/value"].resize((5, 3, 2)),
                     "/particles/flow/position/value: shape (")
    expect_different(base, folder, "maximum-shape",
                     lambda f: replace_dataset(f, "particles/flow/position/step", np.arange(4, dtype="<i8")),
                     "/particles/flow/position/step: maximum shape")
    expect_different(base, folder, "dtype",
                     lambda f: replace_dataset(f, "particles/flow/spin", np.array([0.0, 1.5, np.nan], dtype="<f4")),
                     "/particles/flow/spin: type float", "8 B little-endian", "4 B little-endian")
    expect_different(base, folder, "byte-order",
                     lambda f: replace_dataset(f, "particles/flow/spin", np.array([0.0, 1.5, np.nan], dtype=">f8")),
                     "/particles/flow/spin: type float", "8 B little-endian", "8 B big-endian")
    expect_different(base, folder, "one-bit",
                     lambda f: flip_bit(f, "particles/flow/position/value", 17, 0),
                     "/particles/flow/position/value: values differ at [2, 2, 1]")
    expect_different(base, folder, "nan-payload",
                     lambda f: f["particles/flow/spin"].__setitem__(2, nan_with_payload(1)),
                     "/particles/flow/spin: values differ at [2]")
    expect_different(base, folder, "negative-zero",
                     lambda f: f["particles/flow/spin"].__setitem__(0, -0.0),
                     "/particles/flow/spin: values differ at [0]")
    expect_different(base, folder, "attribute-value",
                     lambda f: f["parameters"].attrs.__setitem__("dt_s", np.nextafter(1e-3, 1)),
                     "/parameters@dt_s: attribute values differ")
    expect_different(base, folder, "attribute-array-value",
                     lambda f: f["parameters"].attrs.__setitem__("edges", np.array([25.0, -0.0])),
                     "/parameters@edges: attribute values differ")
    expect_different(base, folder, "attribute-missing",
                     lambda f: f["particles/flow/position/value"].attrs.__delitem__("unit"),
                     "/particles/flow/position/value@unit: attribute only in the")
    expect_different(base, folder, "attribute-type",
                     lambda f: f["particles/flow"].attrs.__setitem__("count", np.int64(3)),
                     "/particles/flow@count: attribute type", "integer 4 B", "integer 8 B")
    expect_different(base, folder, "extra-dataset",
                     lambda f: f.create_dataset("particles/flow/radius", data=np.ones(3)),
                     "/particles/flow/radius: only in the")
    expect_different(base, folder, "extra-group",
                     lambda f: f.create_group("observables/contacts"),
                     "/observables: only in the")
    expect_different(base, folder, "empty-extra-group",
                     lambda f: f["particles"].create_group("bed"),
                     "/particles/bed: only in the")
    expect_different(base, folder, "string-vs-number",
                     lambda f: replace_dataset(f, "parameters/scene_yaml", 20.0),
                     "/parameters/scene_yaml: type", "string 8 B variable-length UTF-8", "float 8 B")
    expect_different(base, folder, "string-value",
                     lambda f: replace_dataset(f, "parameters/scene_yaml", "chute:\n  angle_deg: 21\n",
                                               dtype=h5py.string_dtype()),
                     "/parameters/scene_yaml: values differ")
    expect_different(base, folder, "string-kind",
                     lambda f: replace_dataset(f, "parameters/scene_yaml", np.bytes_("chute:\n  angle_deg: 20\n")),
                     "/parameters/scene_yaml: type string")
    expect_different(base, folder, "string-character-set",
                     lambda f: replace_dataset(f, "parameters/scene_yaml", "chute:\n  angle_deg: 20\n",
                                               dtype=h5py.string_dtype(encoding="ascii")),
                     "/parameters/scene_yaml: type", "variable-length UTF-8", "variable-length ASCII")
    expect_different(base, folder, "attribute-string-vs-number",
                     lambda f: f["particles/flow/position/value"].attrs.__setitem__("unit", 1.0),
                     "/particles/flow/position/value@unit: attribute type")
    expect_different(base, folder, "soft-link-target",
                     lambda f: (f.__delitem__("alias"), f.__setitem__("alias", h5py.SoftLink("/particles"))),
                     "/alias: soft link to")
    expect_different(base, folder, "link-vs-dataset",
                     lambda f: (f.__delitem__("alias"), f.create_dataset("alias", data=np.array([0.0, 1.5, np.nan]))),
                     "/alias: ", "soft link", "dataset")

    # Only the compared paths count, and only what an exclude names is left out.
    edited = variant(base, folder, "edited", lambda f: f.attrs.__setitem__("created_utc", "2026-12-25T14:00:00Z"))
    check(h5same(base, edited).returncode == 1, "a changed file-level timestamp differs")
    r = h5same(base, edited, "--exclude-attr", "/@created_utc")
    check(r.returncode == 0, "--exclude-attr /@created_utc leaves out that attribute", repr(r))
    r = h5same(base, edited, "/particles")
    check(r.returncode == 0, "a path that holds no difference is identical", repr(r))
    spin = variant(base, folder, "spin", lambda f: f["particles/flow/spin"].__setitem__(0, -0.0))
    r = h5same(base, spin, "--exclude", "/particles/flow/spin", "--exclude", "/alias")
    check(r.returncode == 0, "--exclude leaves out the dataset (and the link to it)", repr(r))
    r = h5same(base, spin, "--exclude", "/particles/flow/position")
    check(r.returncode == 1 and "/particles/flow/spin" in r.stdout, "an exclude elsewhere leaves the difference", repr(r))
    r = h5same(base, copy, "--exclude", "/no/such/path")
    check(r.returncode == 0 and "matches nothing" in r.stderr, "an exclude that matches nothing is reported", repr(r))

    many = variant(base, folder, "many", lambda f: [f.create_dataset(f"extra{k}", data=[k]) for k in range(30)])
    r = h5same(base, many, "--max-differences", "5")
    check(r.returncode == 1 and len(r.stdout.splitlines()) == 5, "--max-differences 5 prints 5 lines", repr(r))

    # A slice boundary inside the data: the difference is found past the first 16 MiB slice.
    big_a = os.path.join(folder, "big-a.h5")
    with h5py.File(big_a, "w") as f:
        f.create_dataset("x", data=np.zeros((3_000_000,)), chunks=(100_000,))
    big_b = variant(big_a, folder, "big-b", lambda f: f["x"].__setitem__(2_999_999, 5e-324))
    r = h5same(big_a, big_b)
    check(r.returncode == 1 and "/x: values differ at [2999999]" in r.stdout, "a difference in the last slice", repr(r))

    r = h5same(base, os.path.join(folder, "missing.h5"))
    check(r.returncode == 2 and "missing.h5" in r.stderr, "a missing file exits 2 naming it", repr(r))
    not_hdf5 = os.path.join(folder, "text.h5")
    with open(not_hdf5, "w") as out:
        out.write("not HDF5\n")
    r = h5same(base, not_hdf5)
    check(r.returncode == 2 and "text.h5" in r.stderr, "a file that is not HDF5 exits 2 naming it", repr(r))
    r = h5same(base, copy, "/no/such/group")
    check(r.returncode == 2 and "/no/such/group" in r.stderr, "a path in neither file exits 2 naming it", repr(r))
    r = h5same(base, copy, "--exclude-attr", "created_utc")
    check(r.returncode == 2, "an attribute exclude without PATH@ is a usage error", repr(r))
    r = subprocess.run([H5SAME, base], capture_output=True, text=True)
    check(r.returncode == 2, "one file is a usage error", repr(r))

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("all checks passed")
