#!/usr/bin/env python3
"""Fails when a file includes a header of a higher layer (docs/architecture.md).

Usage: tools/check_layers.py [ROOT]

Every header of include/pchekov/ and src/ has a layer below; a file may include headers of its
own layer and of lower ones only, and a public header only public ones. A .cc file has the
layer of its header (src/study/ is the study layer, tools/cli/, tools/bench/ and the Python
module's python/src/ the top). The CLI and the Python module, like any user of the library,
include public headers only (the benchmarks may reach into private ones). A header missing
from the table is an error too, so that the table stays complete.
"""
import pathlib
import re
import sys

LAYERS = [
    ("base", ["error", "context", "data", "mujoco_log", "io", "hash", "parallel", "timing",
              "custom_entries", "subprocess", "json_reader"]),
    ("model", ["noise", "robot", "collision", "path", "ik", "joint_drive"]),
    ("planning", ["roadmap", "ompl_roadmap", "trajopt", "ipopt_solver", "qp_solver", "planner",
                  "baseline", "queries", "time_scaling"]),
    ("uncertainty", ["lqg", "quadrature", "risk", "pchekov"]),
    ("execution", ["executor"]),
    ("evaluation", ["evaluation", "validation"]),
    ("rendering", ["render"]),
    ("files", ["plan_io", "execution_io", "rate_json"]),
    ("study", ["experiment"]),
    ("tools", []),
]
LEVEL = {name: level for level, (_, names) in enumerate(LAYERS) for name in names}
TOP = len(LAYERS) - 1
# users of the library: public headers only
PUBLIC_ONLY = ("tools/cli/", "python/src/")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def layer_of(path, root):
    rel = path.relative_to(root).as_posix()
    if rel.startswith(("tools/", "tests/", "python/")):
        return TOP
    if rel.startswith("src/study/"):
        return LEVEL["experiment"]
    return LEVEL.get(path.stem)


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
    files = [*root.glob("include/pchekov/*.h"), *root.glob("src/*.h"), *root.glob("src/*.cc"),
             *root.glob("src/study/*.cc"), *root.glob("tools/cli/*.cc"),
             *root.glob("tools/cli/*.h"), *root.glob("tools/bench/*.cc"),
             *root.glob("python/src/*.cc"), *root.glob("python/src/*.h")]
    problems = []
    for path in files:
        rel = path.relative_to(root).as_posix()
        level = layer_of(path, root)
        if level is None:
            problems.append(f"{rel}: not in the layer table of tools/check_layers.py")
            continue
        for included in INCLUDE.findall(path.read_text()):
            stem = pathlib.PurePosixPath(included).stem
            if stem not in LEVEL:
                continue  # a file of the tools themselves (commands.h, bench_stats.h)
            public = included.startswith("pchekov/")
            if rel.startswith("include/") and not public:
                problems.append(f"{rel}: the public header includes the private \"{included}\"")
            if rel.startswith(PUBLIC_ONLY) and not public:
                problems.append(f"{rel}: includes the library's private \"{included}\"; use "
                                f"the public headers (include/pchekov/)")
            if LEVEL[stem] > level:
                problems.append(f"{rel} ({LAYERS[level][0]}) includes \"{included}\" "
                                f"({LAYERS[LEVEL[stem]][0]}), a higher layer")
    for p in problems:
        print(p)
    if problems:
        print(f"check_layers: {len(problems)} bad includes (above)", file=sys.stderr)
        return 1
    print(f"check_layers: {len(files)} files, every include points down or across")
    return 0


if __name__ == "__main__":
    sys.exit(main())
