"""The sweep file: read with line numbers, validated, and expanded into the task list.

A sweep file names a base scene, the axes (scene keys and their values, or named sets of
overrides), how the axes combine (product or zip) and the output folder. Every error names the
file, the line, the key and what would be valid (SweepError). The reference of every key is
docs/guide/sweeps.md; KEYS below is the same list in code.
"""
import dataclasses
import decimal
import difflib
import itertools
import os
import re

import yaml

TASK_LIST = "tasks.tsv"
MAX_TASKS = 1_000_000
NAME_CHARS = re.compile(r"[^A-Za-z0-9._+=-]")
# A line break or another control character in a path would end a line of tasks.tsv, a log's
# header or an sbatch directive: such paths are refused, everything else is taken as it is.
CONTROL_CHARS = re.compile(r"[\x00-\x1f\x7f\x85\u2028\u2029]")


class SweepError(Exception):
    """A sweep file that cannot be used: `path:line: key: problem`."""

    def __init__(self, path, line, key, problem):
        shown = repr(path) if CONTROL_CHARS.search(path) else path
        where = f"{shown}:{line}" if line else shown
        super().__init__(f"{where}: {key}: {problem}" if key else f"{where}: {problem}")
        self.path, self.line, self.key = path, line, key


# Top-level keys, the keys of the sections, and what each accepts (for the messages).
KEYS = {
    "scene": "a scene file (YAML); a relative path is taken from the sweep file's folder",
    "output": "the sweep's output folder; a relative path is taken from the current directory",
    "set": "a mapping of scene keys to values applied to every task, e.g. integration.end_time: 60",
    "axes": "a mapping of scene keys to their values (a list, [a, b, ..., z], or a range 1..8), "
            "or of a label to named variants (each a mapping of scene keys, and scene: for its own base scene)",
    "combine": "product (every combination) or zip (the i-th value of every axis)",
    "name": "a task-name template over the axis labels, e.g. '{type}-a{angle_deg}-seed{seed}'",
    "summary": "the gathered observables: energy_times_s, velocity_window",
    "slurm": "sbatch options: time, mem, max_parallel, partition, cpus_per_task, signal_before_s, "
             "options, gather_time, gather_mem",
}
SUMMARY_KEYS = {
    "energy_times_s": "a list of times in s (>= 0) at which the kinetic energy is read",
    "velocity_window": "the last fraction of the run the mean velocity is taken over: 0 < x <= 1",
}
SLURM_KEYS = {
    "time": "the time limit of one task, as sbatch takes it: MM, HH:MM:SS or D-HH:MM:SS",
    "mem": "the memory of one task, as sbatch --mem takes it: e.g. 500M, 2G",
    "max_parallel": "an integer >= 1: at most this many tasks of the array run at once (%M)",
    "partition": "a partition name (letters, digits and . _ + -), or several separated by commas",
    "cpus_per_task": "an integer >= 1",
    "signal_before_s": "an integer >= 1: seconds before the time limit at which SIGTERM is sent",
    "options": "a list of further sbatch options, each one string, e.g. ['--account=abc']",
    "gather_time": "the time limit of the gather job (default 00:30:00)",
    "gather_mem": "the memory of the gather job (default 2G)",
}
SLURM_DEFAULTS = {"time": "01:00:00", "mem": "1G", "max_parallel": 100, "partition": None,
                  "cpus_per_task": 1, "signal_before_s": 60, "options": [],
                  "gather_time": "00:30:00", "gather_mem": "2G"}
SUMMARY_DEFAULTS = {"energy_times_s": ["10", "30", "60"], "velocity_window": "0.2"}
SLURM_TIME = re.compile(r"^(\d+|\d+:\d{2}|\d+:\d{2}:\d{2}|\d+-\d+|\d+-\d+:\d{2}|\d+-\d+:\d{2}:\d{2})$")
SLURM_MEM = re.compile(r"^\d+[KMGT]?$")
SLURM_PARTITION = re.compile(r"^[A-Za-z0-9_.+-]+(,[A-Za-z0-9_.+-]+)*$")
SLURM_PATTERNS = {"time": SLURM_TIME, "gather_time": SLURM_TIME, "mem": SLURM_MEM, "gather_mem": SLURM_MEM,
                  "partition": SLURM_PARTITION}


def slurm_value_problem(key, text):
    """None when `text` is a valid value of slurm.KEY (a string option), else what is valid."""
    pattern = SLURM_PATTERNS.get(key)
    if pattern is not None and not pattern.match(text):
        return f"'{text}' is not valid; valid: {SLURM_KEYS[key]}"
    return None


@dataclasses.dataclass
class Axis:
    key: str            # a scene key, or the label of a variant axis
    label: str          # its name in task names and templates
    line: int
    values: list        # value texts (scene axis) or variant labels
    variants: dict = None   # label -> [(key, value text, line)] for a variant axis
    scenes: dict = None     # label -> (scene as written, absolute path) for variants with scene:
    value_lines: list = None


@dataclasses.dataclass
class Task:
    index: int
    name: str
    scene_text: str     # the base scene as the sweep file writes it (from its folder)
    overrides: list     # [(scene key, value text)], in the order they are applied
    picks: list = None  # the value (or variant label) of each axis
    scene: str = ""     # the base scene's absolute path

    @property
    def output(self):
        return f"runs/{self.name}.h5"

    def line(self):
        return "\t".join([str(self.index), self.name, self.output, self.scene_text] +
                         [f"{k}={v}" for k, v in self.overrides])


@dataclasses.dataclass
class Sweep:
    path: str           # the sweep file as given
    text: str
    scene: str          # absolute path of the base scene
    scene_as_written: str
    output: str         # absolute path of the output folder
    sets: list          # [(key, value text, line)]
    axes: list
    combine: str
    template: str
    summary: dict
    slurm: dict
    key_lines: dict     # scene key -> line in the sweep file where it is set or swept

    def tasks(self):
        return expand(self)

    def task_list_text(self, tasks=None):
        tasks = self.tasks() if tasks is None else tasks
        head = ["# chute-sim sweep task list (written by scripts/sweep; one line per task)",
                "# index\tname\toutput\tscene (from the sweep file's folder)\toverrides (key=value, applied in order)"]
        return "\n".join(head + [t.line() for t in tasks]) + "\n"


# ---- reading YAML nodes with their lines

def _line(node):
    return node.start_mark.line + 1


def _items(path, node, where):
    """(key, key node, value node) of a mapping node; duplicate and non-string keys are errors."""
    if not isinstance(node, yaml.MappingNode):
        raise SweepError(path, _line(node), where, f"must be a mapping (key: value lines), not {_kind(node)}")
    seen = {}
    out = []
    for k, v in node.value:
        if not isinstance(k, yaml.ScalarNode):
            raise SweepError(path, _line(k), where, "keys must be plain names")
        if k.value in seen:
            raise SweepError(path, _line(k), _join(where, k.value),
                             f"given twice (first on line {seen[k.value]})")
        seen[k.value] = _line(k)
        out.append((k.value, k, v))
    return out


def _join(where, key):
    return f"{where}.{key}" if where else key


def _kind(node):
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return f"the value '{node.value}'"


def _unknown(path, k, key, where, valid):
    near = difflib.get_close_matches(key, list(valid), n=1)
    hint = f"; did you mean '{near[0]}'?" if near else ""
    raise SweepError(path, _line(k), _join(where, key),
                     f"unknown key{hint} (valid: {', '.join(valid)})")


def _scalar(path, node, where, what="a value"):
    """The text of a scalar value (as written: 2.5e-4 stays 2.5e-4)."""
    if not isinstance(node, yaml.ScalarNode):
        raise SweepError(path, _line(node), where, f"must be {what}, not {_kind(node)}")
    if node.tag.endswith(":null") and node.style is None:
        raise SweepError(path, _line(node), where, f"has no value; valid: {what}")
    if CONTROL_CHARS.search(node.value):
        raise SweepError(path, _line(node), where, "a value must not contain a tab, a line break or another control character")
    return node.value


DECIMAL_EXPONENT = 308   # a double's: exact grid arithmetic stays far inside Decimal's range


def _decimal(text):
    """The number a text writes, when it is one a double can hold (|exponent| <= 308)."""
    try:
        d = decimal.Decimal(text)
    except decimal.InvalidOperation:
        return None
    return d if d.is_finite() and abs(d.adjusted()) <= DECIMAL_EXPONENT else None


def _int_at_least(path, node, where, low):
    text = _scalar(path, node, where, f"an integer >= {low}")
    if not re.fullmatch(r"[+-]?\d+", text) or int(text) < low:
        raise SweepError(path, _line(node), where, f"'{text}' is not valid; valid: an integer >= {low}")
    return int(text)


def _number_text(d, integral):
    if integral:
        return str(int(d))
    s = format(d.normalize(), "f")
    return s


# ---- axis values

def _axis_values(path, key, node):
    """Value texts of a scene axis, with the line of each."""
    where = f"axes.{key}"
    if isinstance(node, yaml.ScalarNode):
        text = _scalar(path, node, where)
        m = re.fullmatch(r"\s*([+-]?\d+)\s*\.\.\s*([+-]?\d+)\s*", text) if node.style is None else None
        if m:
            a, b = int(m.group(1)), int(m.group(2))
            if b < a:
                raise SweepError(path, _line(node), where, f"range {text} is empty; valid: a..b with a <= b, e.g. 1..8")
            if b - a + 1 > MAX_TASKS:
                raise SweepError(path, _line(node), where, f"range {text} has more than {MAX_TASKS} values")
            return [str(v) for v in range(a, b + 1)], [_line(node)] * (b - a + 1)
        return [text], [_line(node)]
    if not isinstance(node, yaml.SequenceNode):
        raise SweepError(path, _line(node), where, "must be a list of values, a range such as 1..8, or one value")
    if not node.value:
        raise SweepError(path, _line(node), where, "has no values; valid: a list of one value or more")
    items = node.value
    dots = [i for i, n in enumerate(items) if isinstance(n, yaml.ScalarNode) and n.style is None and n.value == "..."]
    if not dots:
        texts = [_scalar(path, n, f"{where}[{i}]") for i, n in enumerate(items)]
        return texts, [_line(n) for n in items]
    # [a, b, ..., z]: the step is b - a, and z must be on the grid
    usage = "[first, second, ..., last] with numbers, e.g. [10, 12.5, ..., 30]"
    if len(dots) > 1 or dots[0] < 2 or dots[0] != len(items) - 2:
        raise SweepError(path, _line(node), where, f"'...' must stand between the first values and the last one; valid: {usage}")
    head = [_scalar(path, n, f"{where}[{i}]") for i, n in enumerate(items[:-2])]
    last = _scalar(path, items[-1], f"{where}[{len(items) - 1}]")
    nums = [_decimal(t) for t in head + [last]]
    for t, d, n in zip(head + [last], nums, items[:-2] + items[-1:]):
        if d is None:
            raise SweepError(path, _line(n), where, f"'{t}' is not a number a double holds "
                                                    f"(exponent within +-{DECIMAL_EXPONENT}); valid: {usage}")
    step = nums[1] - nums[0]
    if step == 0:
        raise SweepError(path, _line(node), where, f"the step {head[1]} - {head[0]} is 0; valid: {usage}")
    for i in range(2, len(head)):
        if nums[i] - nums[i - 1] != step:
            raise SweepError(path, _line(items[i]), where, f"'{head[i]}' does not continue the step {step} of the first two values")
    count = (nums[-1] - nums[0]) / step
    if count < len(head) - 1 or count != count.to_integral_value():
        raise SweepError(path, _line(items[-1]), where,
                         f"the last value {last} is not on the grid {head[0]} + k * {step} (k = {len(head) - 1}, {len(head)}, ...)")
    if count + 1 > MAX_TASKS:
        raise SweepError(path, _line(node), where, f"more than {MAX_TASKS} values")
    integral = all(re.fullmatch(r"[+-]?\d+", t) for t in head + [last])
    values = [_number_text(nums[0] + k * step, integral) for k in range(int(count) + 1)]
    return values, [_line(node)] * len(values)


def _variant_axis(path, label, node, here):
    where = f"axes.{label}"
    variants, scenes = {}, {}
    for name, k, v in _items(path, node, where):
        if NAME_CHARS.search(name) or not name:
            raise SweepError(path, _line(k), _join(where, name),
                             "a variant's label may hold only letters, digits and . _ + = -")
        if isinstance(v, yaml.ScalarNode) and v.tag.endswith(":null"):
            variants[name] = []
            continue
        entries = []
        for key, kk, vv in _items(path, v, _join(where, name)):
            text = _scalar(path, vv, _join(_join(where, name), key))
            if key == "scene":   # the variant's own base scene
                scene = os.path.normpath(os.path.join(here, text))
                check_path_text(path, scene, "the scene", _line(vv), _join(_join(where, name), key))
                if not os.path.isfile(scene):
                    raise SweepError(path, _line(vv), _join(_join(where, name), key), f"no such file: {scene}")
                scenes[name] = (text, scene)
                continue
            entries.append((key, text, _line(kk)))
        variants[name] = entries
    if not variants:
        raise SweepError(path, _line(node), where, "has no variants")
    return variants, scenes


# ---- the file

def check_path_text(path, text, what, line=0, key=""):
    """Refuses a path holding a control character (named by its code), before anything is run."""
    m = CONTROL_CHARS.search(text)
    if m:
        raise SweepError(path, line, key, f"{what} {text!r} holds the control character {m.group()!r}; "
                                          f"valid: a path without line breaks, tabs or other control characters")


def load(path, output=None, scene_keys=None):
    """Parse and validate a sweep file. `output` (the --out option) replaces its output folder;
    `scene_keys` (the keys chute-sim knows, from `check --keys`) checks every scene key named."""
    check_path_text(path, os.path.abspath(path), "the sweep file's path")
    if output is not None:
        check_path_text(path, os.path.abspath(output), "the output folder (--out)")
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as exc:
        raise SweepError(path, 0, "", f"cannot read the sweep file: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        with open(path, "rb") as f:
            line = f.read(exc.start).count(b"\n") + 1
        raise SweepError(path, line, "", f"not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start}); "
                                         f"valid: a sweep file saved as UTF-8") from None
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise SweepError(path, mark.line + 1 if mark else 0, "", f"not valid YAML: {getattr(exc, 'problem', exc)}") from None
    if root is None:
        raise SweepError(path, 0, "", "the file is empty; it needs scene, output and axes")
    top = {}
    for key, k, v in _items(path, root, ""):
        if key not in KEYS:
            _unknown(path, k, key, "", KEYS)
        top[key] = (k, v)
    for need in ("scene", "output", "axes"):
        if need not in top:
            raise SweepError(path, 0, need, f"missing; valid: {KEYS[need]}")
    here = os.path.dirname(os.path.abspath(path))

    scene_text = _scalar(path, top["scene"][1], "scene", "a file path")
    scene = os.path.normpath(os.path.join(here, scene_text))
    check_path_text(path, scene, "the scene", _line(top["scene"][1]), "scene")
    if not os.path.isfile(scene):
        raise SweepError(path, _line(top["scene"][1]), "scene", f"no such file: {scene}")
    out_text = _scalar(path, top["output"][1], "output", "a folder path")
    out = os.path.abspath(output if output else out_text)
    check_path_text(path, out, "the output folder", _line(top["output"][1]), "output")

    key_lines = {}

    def scene_key(key, node, where):
        if scene_keys is not None and key not in scene_keys:
            near = difflib.get_close_matches(key, sorted(scene_keys), n=1)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise SweepError(path, _line(node), where, f"unknown scene key '{key}'{hint} (chute-sim check --keys lists them)")
        if key in key_lines:
            raise SweepError(path, _line(node), where, f"'{key}' is already given on line {key_lines[key]}; give each key in one place")
        key_lines[key] = _line(node)

    sets = []
    if "set" in top:
        for key, k, v in _items(path, top["set"][1], "set"):
            scene_key(key, k, f"set.{key}")
            sets.append((key, _scalar(path, v, f"set.{key}"), _line(k)))

    axes = []
    for key, k, v in _items(path, top["axes"][1], "axes"):
        if isinstance(v, yaml.MappingNode):
            variants, scenes = _variant_axis(path, key, v, here)
            for entries in variants.values():
                for sk, _, line in entries:
                    if scene_keys is not None and sk not in scene_keys:
                        near = difflib.get_close_matches(sk, sorted(scene_keys), n=1)
                        hint = f"; did you mean '{near[0]}'?" if near else ""
                        raise SweepError(path, line, f"axes.{key}", f"unknown scene key '{sk}'{hint}")
                    if sk in key_lines:
                        raise SweepError(path, line, f"axes.{key}", f"'{sk}' is already given on line {key_lines[sk]}; give each key in one place")
            for entries in variants.values():
                for sk, _, line in entries:
                    key_lines.setdefault(sk, line)
            axes.append(Axis(key, key, _line(k), list(variants), variants, scenes, [_line(k)] * len(variants)))
        else:
            scene_key(key, k, f"axes.{key}")
            values, lines = _axis_values(path, key, v)
            axes.append(Axis(key, key.rpartition(".")[2], _line(k), values, None, None, lines))
    if not axes:
        raise SweepError(path, _line(top["axes"][1]), "axes", "no axes; valid: " + KEYS["axes"])
    labels = [a.label for a in axes]
    for a in axes:
        if a.variants is None and labels.count(a.label) > 1:
            a.label = a.key

    combine = "product"
    if "combine" in top:
        combine = _scalar(path, top["combine"][1], "combine")
        if combine not in ("product", "zip"):
            raise SweepError(path, _line(top["combine"][1]), "combine", f"'{combine}' is not valid; valid: product, zip")
    if combine == "product":
        for a in axes:
            dup = next((x for x in a.values if a.values.count(x) > 1), None)
            if dup is not None:
                raise SweepError(path, a.line, f"axes.{a.key}", f"the value {dup} is given twice")
    if combine == "zip":
        n = len(axes[0].values)
        for a in axes[1:]:
            if len(a.values) != n:
                raise SweepError(path, a.line, f"axes.{a.key}",
                                 f"has {len(a.values)} values but axes.{axes[0].key} has {n}; combine: zip needs the same number on every axis")
    count = 1
    for a in axes:
        count = len(a.values) if combine == "zip" else count * len(a.values)
    if count > MAX_TASKS:
        raise SweepError(path, _line(top["axes"][1]), "axes", f"{count} tasks; at most {MAX_TASKS} in one sweep")

    template = ""
    if "name" in top:
        template = _scalar(path, top["name"][1], "name", "a template such as '{angle_deg}-seed{seed}'")
        fields = re.findall(r"{([^{}]*)}", template)
        for fld in fields:
            if fld not in [a.label for a in axes]:
                raise SweepError(path, _line(top["name"][1]), "name",
                                 f"'{{{fld}}}' is not an axis label; valid: {', '.join('{' + a.label + '}' for a in axes)}")

    summary = dict(SUMMARY_DEFAULTS)
    if "summary" in top:
        for key, k, v in _items(path, top["summary"][1], "summary"):
            if key not in SUMMARY_KEYS:
                _unknown(path, k, key, "summary", SUMMARY_KEYS)
            where = f"summary.{key}"
            if key == "energy_times_s":
                if not isinstance(v, yaml.SequenceNode):
                    raise SweepError(path, _line(v), where, f"must be a list; valid: {SUMMARY_KEYS[key]}")
                times = []
                for n in v.value:
                    t = _scalar(path, n, where)
                    d = _decimal(t)
                    if d is None or d < 0:
                        raise SweepError(path, _line(n), where, f"'{t}' is not valid; valid: {SUMMARY_KEYS[key]}")
                    times.append(t)
                summary[key] = times
            else:
                t = _scalar(path, v, where)
                d = _decimal(t)
                if d is None or not 0 < d <= 1:
                    raise SweepError(path, _line(v), where, f"'{t}' is not valid; valid: {SUMMARY_KEYS[key]}")
                summary[key] = t

    slurm = dict(SLURM_DEFAULTS)
    if "slurm" in top:
        for key, k, v in _items(path, top["slurm"][1], "slurm"):
            if key not in SLURM_KEYS:
                _unknown(path, k, key, "slurm", SLURM_KEYS)
            where = f"slurm.{key}"
            if key in ("max_parallel", "cpus_per_task", "signal_before_s"):
                slurm[key] = _int_at_least(path, v, where, 1)
            elif key == "options":
                if not isinstance(v, yaml.SequenceNode):
                    raise SweepError(path, _line(v), where, f"must be a list; valid: {SLURM_KEYS[key]}")
                opts = [_scalar(path, n, where) for n in v.value]
                for n, o in zip(v.value, opts):
                    if not o.startswith("-"):
                        raise SweepError(path, _line(n), where, f"'{o}' is not an option; valid: {SLURM_KEYS[key]}")
                slurm[key] = opts
            else:
                t = _scalar(path, v, where)
                problem = slurm_value_problem(key, t)
                if problem:
                    raise SweepError(path, _line(v), where, problem)
                slurm[key] = t

    sweep = Sweep(path=path, text=text, scene=scene, scene_as_written=scene_text, output=out, sets=sets,
                  axes=axes, combine=combine, template=template, summary=summary, slurm=slurm,
                  key_lines=key_lines)
    expand(sweep)   # names: unique and usable as file names
    return sweep


def _task_name(sweep, picks):
    if sweep.template:
        name = sweep.template.format(**{a.label: v for a, v in zip(sweep.axes, picks)})
    else:
        name = "__".join(f"{a.label}={v}" for a, v in zip(sweep.axes, picks))
    parts = [NAME_CHARS.sub("_", p) for p in name.split("/")] if sweep.template else [NAME_CHARS.sub("_", name)]
    return "/".join(parts)


def expand(sweep):
    """The tasks in their fixed order: the product (last axis fastest) or the zip of the axes,
    in the order the file lists them. The same file always gives the same list."""
    combos = (zip(*[a.values for a in sweep.axes]) if sweep.combine == "zip"
              else itertools.product(*[a.values for a in sweep.axes]))
    tasks, names = [], {}
    for i, picks in enumerate(combos):
        overrides = [(k, v) for k, v, _ in sweep.sets]
        scene_text, scene = sweep.scene_as_written, sweep.scene
        for a, v in zip(sweep.axes, picks):
            if a.variants is None:
                overrides.append((a.key, v))
            else:
                overrides.extend((k, val) for k, val, _ in a.variants[v])
                if v in a.scenes:
                    scene_text, scene = a.scenes[v]
        name = _task_name(sweep, picks)
        bad = not name or any(p in ("", ".", "..") for p in name.split("/"))
        if bad:
            raise SweepError(sweep.path, 0, "name", f"task {i} gets the name '{name}', which is not a usable file name")
        if name in names:
            raise SweepError(sweep.path, 0, "name" if sweep.template else "axes",
                             f"tasks {names[name]} and {i} both get the name '{name}'"
                             + ("; put every axis in the name template" if sweep.template else
                                "; values that differ only in characters other than letters, digits and . _ + = - clash"))
        names[name] = i
        tasks.append(Task(i, name, scene_text, overrides, list(picks), scene))
    return tasks


def read_task_list(path):
    """Tasks from a task list file (TASK_LIST), as expand() writes them."""
    tasks = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            cols = line.rstrip("\n").split("\t")
            overrides = [tuple(c.split("=", 1)) for c in cols[4:]]
            tasks.append(Task(int(cols[0]), cols[1], cols[3], overrides))
    return tasks
