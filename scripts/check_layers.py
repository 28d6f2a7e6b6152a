#!/usr/bin/env python3
"""Checks the floors of the tree: cl/ under host/ under scheduler/ under the
public API (include/hetsim/, api/) under the applications (apps/, demos/,
bench/, tests/, python/).

- A file includes only files of its own floor or below, each named with its
  folder ("host/scene.h", not "scene.h").
- The public headers pull in no oneTBB, OpenCL C++ or scheduler header,
  directly or through the headers they include.
- Each folder's CMake target links only to targets of its floor or below.

Prints each violation as FILE:LINE: what, and exits 1 if there is any."""
import pathlib
import re
import sys

ROOT = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent.parent)
FLOOR_OF_FOLDER = {"cl": 0, "host": 1, "scheduler": 2, "include": 3, "api": 3,
                   "apps": 4, "demos": 4, "bench": 4, "tests": 4, "python": 4}
FLOOR_NAMES = ["cl", "host", "scheduler", "public API", "applications"]
# Where an include path's first component lives.
FLOOR_OF_INCLUDE = dict(FLOOR_OF_FOLDER, hetsim=3)
FLOOR_OF_TARGET = {"hetsim_cl": 0, "hetsim_host": 1, "hetsim_scheduler": 2, "hetsim": 3, "hetsim::hetsim": 3,
                   "hetsim_outputs": 4, "hetsim_apps": 4}
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')
SYSTEM_INCLUDE = re.compile(r"^\s*#\s*include\s*<([^>]+)>")
NOT_PUBLIC = (re.compile(r"^tbb/|^oneapi/"), re.compile(r"^CL/(opencl|cl2)\.hpp$"))

problems = []


def sources():
    for folder in FLOOR_OF_FOLDER:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in (".h", ".cpp", ".cl") and path.is_file():
                yield path


def resolve(include):
    if include.startswith("hetsim/"):
        return ROOT / "include" / include
    return ROOT / include


for path in sources():
    rel = path.relative_to(ROOT)
    floor = FLOOR_OF_FOLDER[rel.parts[0]]
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        match = INCLUDE.match(line)
        if not match:
            continue
        include = match.group(1)
        first = include.split("/")[0]
        if "/" not in include or first not in FLOOR_OF_INCLUDE:
            problems.append(f"{rel}:{number}: #include \"{include}\" does not name its folder (cl/, host/, scheduler/, hetsim/, apps/, ...)")
            continue
        if not resolve(include).is_file():
            problems.append(f"{rel}:{number}: #include \"{include}\" is not a file of the tree")
        target = FLOOR_OF_INCLUDE[first]
        if target > floor:
            problems.append(f"{rel}:{number}: {FLOOR_NAMES[floor]} includes \"{include}\" from the floor above it ({FLOOR_NAMES[target]})")

# The public headers' closure.
seen, todo = set(), sorted((ROOT / "include" / "hetsim").glob("*.h"))
while todo:
    path = todo.pop()
    if path in seen:
        continue
    seen.add(path)
    for number, line in enumerate(path.read_text().splitlines(), 1):
        rel = path.relative_to(ROOT)
        system = SYSTEM_INCLUDE.match(line)
        if system and any(p.search(system.group(1)) for p in NOT_PUBLIC):
            problems.append(f"{rel}:{number}: the public headers pull in <{system.group(1)}>")
        match = INCLUDE.match(line)
        if match:
            include = match.group(1)
            if include.startswith("scheduler/"):
                problems.append(f"{rel}:{number}: the public headers pull in \"{include}\"")
            if resolve(include).is_file():
                todo.append(resolve(include))

# Each folder's targets link downward only.
LINK = re.compile(r"target_link_libraries\(\s*(\S+)([^)]*)\)", re.S)
for folder, floor in FLOOR_OF_FOLDER.items():
    cmake = ROOT / folder / "CMakeLists.txt"
    if not cmake.is_file():
        continue
    text = cmake.read_text()
    for match in LINK.finditer(text):
        number = text[: match.start()].count("\n") + 1
        for word in match.group(2).split():
            target = FLOOR_OF_TARGET.get(word)
            if target is not None and target > floor:
                problems.append(f"{folder}/CMakeLists.txt:{number}: {match.group(1)} ({FLOOR_NAMES[floor]}) links {word} ({FLOOR_NAMES[target]})")

for problem in problems:
    print(problem)
if problems:
    print(f"check_layers: {len(problems)} violation(s)")
    sys.exit(1)
print(f"check_layers: {sum(1 for _ in sources())} files, every include and link points down a floor or stays on its own")
