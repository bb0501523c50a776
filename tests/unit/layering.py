#!/usr/bin/python3
"""The layers of src/ (ARCHITECTURE.md): a file includes only from its own folder and the folders
before it in LAYERS, and each outside library is included by one folder alone. Exits 1 with
every offending include listed."""
import pathlib
import re
import sys

LAYERS = ["core", "scene", "io", "kernel", "setup", "observe", "run", "app"]
# Outside headers and the one folder allowed to include each.
OWNERS = {r"yaml-cpp/": "scene", r"hdf5\.h|H5[A-Za-z]*\.h": "io", r"CLI/": "app"}

src = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).parents[2] / "src")
include = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
problems, files = [], 0
for path in sorted(src.rglob("*")):
    if path.suffix not in (".hpp", ".cpp") or path.parent == src:
        continue
    layer = path.relative_to(src).parts[0]
    if layer not in LAYERS:
        problems.append(f"{path}: folder '{layer}' is not a layer")
        continue
    files += 1
    for number, line in enumerate(path.read_text().splitlines(), 1):
        m = include.match(line)
        if not m:
            continue
        target = m.group(2)
        where = f"{path.relative_to(src)}:{number}: #include {m.group(1)}{target}"
        for pattern, owner in OWNERS.items():
            if re.match(pattern, target) and layer != owner:
                problems.append(f"{where} (only src/{owner} may include it)")
        if m.group(1) == '"' and "/" in target:
            to = target.split("/")[0]
            if to not in LAYERS:
                problems.append(f"{where} (no layer '{to}')")
            elif LAYERS.index(to) > LAYERS.index(layer):
                problems.append(f"{where} (src/{layer} sits below src/{to})")
        elif m.group(1) == '"' and target != "version.hpp" and not (path.parent / target).exists():
            problems.append(f"{where} (name the layer: \"<layer>/{target}\")")
if files == 0:
    problems.append(f"{src}: no source files found")
for p in problems:
    print(p)
print(f"layering: {files} files, {len(problems)} problems")
sys.exit(1 if problems else 0)
