"""Whether two HDF5 files hold the same objects, bit for bit.

    h5same A.h5 B.h5 [PATH ...] [--exclude PATH] [--exclude-attr PATH@NAME] [--max-differences N]

compares the groups and datasets at each PATH (default: the whole file) recursively: the same
names, kinds (group, dataset, named datatype, soft or external link), HDF5 types (byte order,
size, string kind and character set included), shapes and maximum shapes, attributes (names,
types, shapes, values), and values bit for bit: a NaN equals only a NaN of the same bits, and
-0.0 differs from +0.0. Datasets are read in slices of at most 16 MiB. Exit 0: identical; 1: the
first differences, one line each, naming the path and what differs; 2: a usage error or a file
that cannot be read. h5diff, by contrast, exits 0 for datasets of different shapes.

What legitimately differs between two runs is left out only when named: --exclude leaves out an
object and everything below it, --exclude-attr one attribute of one object; an exclude that
matches nothing in either file is reported on stderr. Two runs of one scene differ in
/parameters@created_utc, and with other --threads in /parameters@threads; a resumed run also in
/parameters/run_status@message and in its /checkpoint slots. A sweep's summary.h5 differs in the
columns of when and where a task ran (/summary/wall_s, /summary/host, /summary/slurm_job).

Importable: same_files(a, b, paths, excluded_paths, excluded_attributes) returns the list of
difference lines.
"""

import argparse
import sys

import h5py
import numpy as np

SLICE_BYTES = 16 * 1024 * 1024


class Unreadable(Exception):
    """A file or object that cannot be opened or read (exit 2)."""


def kind_of(link, obj):
    """The kind of an object as a word, from its link and, for hard links, the object."""
    if isinstance(link, h5py.SoftLink):
        return "soft link"
    if isinstance(link, h5py.ExternalLink):
        return "external link"
    if isinstance(obj, h5py.Group):
        return "group"
    if isinstance(obj, h5py.Dataset):
        return "dataset"
    if isinstance(obj, h5py.Datatype):
        return "named datatype"
    return type(obj).__name__


def type_text(tid):
    """An HDF5 type as the words a difference line shows."""
    cls = tid.get_class()
    names = {h5py.h5t.INTEGER: "integer", h5py.h5t.FLOAT: "float", h5py.h5t.STRING: "string",
             h5py.h5t.COMPOUND: "compound", h5py.h5t.ARRAY: "array", h5py.h5t.ENUM: "enum",
             h5py.h5t.VLEN: "vlen", h5py.h5t.OPAQUE: "opaque", h5py.h5t.REFERENCE: "reference",
             h5py.h5t.BITFIELD: "bitfield"}
    words = [names.get(cls, f"class {cls}"), f"{tid.get_size()} B"]
    if cls in (h5py.h5t.INTEGER, h5py.h5t.FLOAT, h5py.h5t.BITFIELD):
        words.append("big-endian" if tid.get_order() == h5py.h5t.ORDER_BE else "little-endian")
    if cls == h5py.h5t.INTEGER:
        words.append("signed" if tid.get_sign() == h5py.h5t.SGN_2 else "unsigned")
    if cls == h5py.h5t.STRING:
        words.append("variable-length" if tid.is_variable_str() else "fixed-length")
        words.append("UTF-8" if tid.get_cset() == h5py.h5t.CSET_UTF8 else "ASCII")
        pads = {h5py.h5t.STR_NULLTERM: "null-terminated", h5py.h5t.STR_NULLPAD: "null-padded",
                h5py.h5t.STR_SPACEPAD: "space-padded"}
        words.append(pads.get(tid.get_strpad(), f"padding {tid.get_strpad()}"))
    return " ".join(words)


def type_difference(ta, tb):
    """None when the two HDF5 types are equal, else 'TYPE_A vs TYPE_B'. H5Tequal does not look at
    a string's character set, so the words are compared too."""
    wa, wb = type_text(ta), type_text(tb)
    if ta == tb and wa == wb:
        return None
    return f"{wa} vs {wb}" if wa != wb else f"{wa} vs another {wb} (H5Tequal)"


def element_rows(values, count):
    """The bits of each of `count` leading elements: a (count, bytes) uint8 array, or for objects
    (variable-length strings and arrays) a list of hashable rows. Compound types go field by
    field, so padding bytes (which numpy may leave uninitialised) never count."""
    values = np.ascontiguousarray(values)
    if values.dtype.names:
        parts = [element_rows(values[name], count) for name in values.dtype.names]
        if all(isinstance(p, np.ndarray) for p in parts):
            return np.concatenate(parts, axis=1)
        as_lists = [p if isinstance(p, list) else [row.tobytes() for row in p] for p in parts]
        return list(zip(*as_lists))
    if values.dtype.kind in "OU":
        flat = values.reshape(count, -1)
        return [tuple((type(v).__name__, v.tobytes() if isinstance(v, np.ndarray) else v) for v in row)
                for row in flat]
    return values.reshape(count, -1).view(np.uint8)


def first_unequal(x, y):
    """The flat index of the first element of x and y (same type and shape) whose bits differ,
    or None."""
    count = x.size
    if count == 0:
        return None
    rx, ry = element_rows(x, count), element_rows(y, count)
    if isinstance(rx, list) or isinstance(ry, list) or rx.shape != ry.shape:
        rx = rx if isinstance(rx, list) else [row.tobytes() for row in rx]
        ry = ry if isinstance(ry, list) else [row.tobytes() for row in ry]
        return next((k for k, (u, v) in enumerate(zip(rx, ry)) if u != v), None)
    unequal = np.any(rx != ry, axis=1)
    return int(np.argmax(unequal)) if unequal.any() else None


def value_text(v):
    """A value for a difference line: a float with its bit pattern, so NaN payloads and -0.0 show."""
    value = np.asarray(v)
    if isinstance(v, (np.floating, float)) and value.dtype.itemsize in (4, 8):
        bits = value.view(np.uint32 if value.dtype.itemsize == 4 else np.uint64)
        return f"{v!r} (0x{int(bits):0{2 * value.dtype.itemsize}x})"
    text = repr(v)
    return text if len(text) <= 80 else text[:77] + "..."


def rows_per_slice(shape, itemsize):
    row = itemsize
    for d in shape[1:]:
        row *= max(d, 1)
    return max(1, SLICE_BYTES // max(row, 1))


def dataset_values_difference(a, b):
    """None when the two datasets (same type and shape) hold the same bits, else the line's text."""
    if a.shape is None:  # a null dataspace holds no values
        return None
    if a.shape == ():
        x, y = np.asarray(a[()]), np.asarray(b[()])
        return None if first_unequal(x.reshape(1), y.reshape(1)) is None else \
            f"values differ: {value_text(x[()])} vs {value_text(y[()])}"
    step = rows_per_slice(a.shape, a.dtype.itemsize)
    for start in range(0, a.shape[0], step):
        x, y = a[start:start + step], b[start:start + step]
        k = first_unequal(x, y)
        if k is not None:
            where = np.unravel_index(k, x.shape)
            index = (where[0] + start,) + tuple(int(i) for i in where[1:])
            return f"values differ at {list(int(i) for i in index)}: " \
                   f"{value_text(x[where])} vs {value_text(y[where])}"
    return None


def attribute_differences(path, a, b, excluded):
    """Lines for the attributes of two objects at `path` that differ."""
    lines = []
    na = {n for n in a.attrs.keys() if (path, n) not in excluded}
    nb = {n for n in b.attrs.keys() if (path, n) not in excluded}
    for n in sorted(na - nb):
        lines.append(f"{path}@{n}: attribute only in the first file")
    for n in sorted(nb - na):
        lines.append(f"{path}@{n}: attribute only in the second file")
    for n in sorted(na & nb):
        ia, ib = a.attrs.get_id(n), b.attrs.get_id(n)
        diff = type_difference(ia.get_type(), ib.get_type())
        if diff:
            lines.append(f"{path}@{n}: attribute type {diff}")
            continue
        if ia.shape != ib.shape:
            lines.append(f"{path}@{n}: attribute shape {ia.shape} vs {ib.shape}")
            continue
        if ia.get_space().get_simple_extent_type() == h5py.h5s.NULL:
            continue
        x, y = np.asarray(a.attrs[n]), np.asarray(b.attrs[n])
        if first_unequal(x.reshape(-1), y.reshape(-1)) is not None:
            shown = (x[()], y[()]) if x.ndim == 0 else (x.tolist(), y.tolist())
            lines.append(f"{path}@{n}: attribute values differ: {value_text(shown[0])} vs {value_text(shown[1])}")
    return lines


def object_differences(path, a, b):
    """Lines for what differs in two objects of the same kind at `path`, below their attributes."""
    if isinstance(a, h5py.Datatype):
        diff = type_difference(a.id, b.id)
        return [f"{path}: named datatype {diff}"] if diff else []
    if not isinstance(a, h5py.Dataset):
        return []
    diff = type_difference(a.id.get_type(), b.id.get_type())
    if diff:
        return [f"{path}: type {diff}"]
    if a.shape != b.shape:
        return [f"{path}: shape {a.shape} vs {b.shape}"]
    if a.maxshape != b.maxshape:
        return [f"{path}: maximum shape {a.maxshape} vs {b.maxshape}"]
    diff = dataset_values_difference(a, b)
    return [f"{path}: {diff}"] if diff else []


class Comparison:
    def __init__(self, fa, fb, excluded_paths, excluded_attributes, limit):
        self.fa, self.fb = fa, fb
        self.excluded_paths = set(excluded_paths)
        self.excluded_attributes = set(excluded_attributes)
        self.limit = limit
        self.lines = []

    def full(self):
        return len(self.lines) >= self.limit

    def add(self, lines):
        self.lines.extend(lines[: max(self.limit - len(self.lines), 0)])

    def compare(self, path):
        """Compares the objects at `path` in both files and, for groups, everything below."""
        if self.full() or path in self.excluded_paths:
            return
        la, lb = link_of(self.fa, path), link_of(self.fb, path)
        if la is None or lb is None:
            if la is None and lb is None:
                raise Unreadable(f"{path} is in neither file")
            self.add([f"{path}: only in the {'first' if lb is None else 'second'} file"])
            return
        oa = None if isinstance(la, (h5py.SoftLink, h5py.ExternalLink)) else self.fa[path]
        ob = None if isinstance(lb, (h5py.SoftLink, h5py.ExternalLink)) else self.fb[path]
        ka, kb = kind_of(la, oa), kind_of(lb, ob)
        if ka != kb:
            self.add([f"{path}: {ka} vs {kb}"])
            return
        if ka == "soft link":
            if la.path != lb.path:
                self.add([f"{path}: soft link to {la.path} vs {lb.path}"])
            return
        if ka == "external link":
            if (la.filename, la.path) != (lb.filename, lb.path):
                self.add([f"{path}: external link to {la.filename}:{la.path} vs {lb.filename}:{lb.path}"])
            return
        self.add(attribute_differences(path, oa, ob, self.excluded_attributes))
        self.add(object_differences(path, oa, ob))
        if isinstance(oa, h5py.Group):
            for name in sorted(set(oa.keys()) | set(ob.keys())):
                self.compare(path.rstrip("/") + "/" + name)


def link_of(f, path):
    """How `path` is linked in f (a hard link for the root), or None when it is absent; a
    dangling soft or external link counts as present, as the link it is."""
    if path == "/":
        return h5py.HardLink()
    parent, _, name = path.rpartition("/")
    try:
        return f[parent or "/"].get(name, getlink=True)
    except (KeyError, ValueError, AttributeError):
        return None


def unmatched_excludes(fa, fb, excluded_paths, excluded_attributes):
    """The excludes that name nothing in either file (likely a typo)."""
    missing = [p for p in excluded_paths if p not in fa and p not in fb]
    for path, name in excluded_attributes:
        if not any(link_of(f, path) is not None and path in f and name in f[path].attrs for f in (fa, fb)):
            missing.append(f"{path}@{name}")
    return missing


def open_file(path):
    try:
        return h5py.File(path, "r")
    except (OSError, ValueError) as e:
        raise Unreadable(f"cannot open {path} as an HDF5 file ({e})") from e


def same_files(a, b, paths=("/",), excluded_paths=(), excluded_attributes=(), limit=20, warn=None):
    """The difference lines between files a and b at `paths` (empty: identical). Raises
    Unreadable when a file or one of its objects cannot be read. `warn` receives a line for each
    exclude that matches nothing."""
    with open_file(a) as fa, open_file(b) as fb:
        comparison = Comparison(fa, fb, excluded_paths, excluded_attributes, limit)
        try:
            for path in paths:
                comparison.compare(normalised(path))
        except (OSError, RuntimeError) as e:
            raise Unreadable(f"cannot read {a} or {b} ({e})") from e
        if warn:
            for missing in unmatched_excludes(fa, fb, excluded_paths, excluded_attributes):
                warn(f"h5same: the exclude {missing} matches nothing in {a} or {b}")
        return comparison.lines


def normalised(path):
    path = "/" + path.strip("/")
    return path


def attribute_exclude(text):
    path, at, name = text.rpartition("@")
    if not at or not name:
        raise argparse.ArgumentTypeError(f"{text!r} is not PATH@NAME (e.g. /parameters@created_utc)")
    return normalised(path), name


def main(argv):
    parser = argparse.ArgumentParser(
        prog="h5same", description="Exit 0 when two HDF5 files hold the same objects bit for bit; 1 with the "
                                   "first differences, one line each; 2 on a usage error or an unreadable file.")
    parser.add_argument("first")
    parser.add_argument("second")
    parser.add_argument("paths", nargs="*", default=["/"], metavar="PATH",
                        help="groups or datasets to compare, the same in both files (default: /)")
    parser.add_argument("--exclude", action="append", default=[], metavar="PATH", type=normalised,
                        help="leave out this object and everything below it (repeatable)")
    parser.add_argument("--exclude-attr", action="append", default=[], metavar="PATH@NAME", type=attribute_exclude,
                        help="leave out this attribute of this object (repeatable)")
    parser.add_argument("--max-differences", type=int, default=20, metavar="N",
                        help="stop after N difference lines (default 20)")
    args = parser.parse_args(argv)
    if args.max_differences < 1:
        parser.error("--max-differences must be at least 1")
    try:
        lines = same_files(args.first, args.second, args.paths or ["/"], args.exclude, args.exclude_attr,
                           args.max_differences, warn=lambda line: print(line, file=sys.stderr))
    except Unreadable as e:
        print(f"h5same: {e}", file=sys.stderr)
        return 2
    for line in lines:
        print(line)
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
