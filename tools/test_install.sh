#!/usr/bin/env bash
# The installed package, as a user gets it: installs build/ into a temporary prefix, builds
# examples/cpp against it from an empty temporary folder (find_package(pchekov)), runs the
# example there (a 300-milestone roadmap, so that the step stays short), the installed
# program's --help, and a small plan and execution through the installed Python module
# (/usr/bin/python3 with PYTHONPATH into the prefix). Nothing it runs may read the source or
# build tree: data come from the prefix. Needs a built build/ (tools/build.sh; PCHEKOV_BUILD names another build folder);
# tools/test.sh runs it after ctest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PCHEKOV_BUILD:-$root/build}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
prefix="$tmp/prefix"
fail() { echo "test_install: $*" >&2; exit 1; }

echo "test_install: installing $build into $prefix"
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" ||
  { cat "$tmp/install.log" >&2; fail "cmake --install failed (above)"; }
for f in bin/pchekov include/pchekov/data.h share/pchekov/scenes/tabletop_pole.xml \
         share/pchekov/models/baxter/baxter.xml lib/cmake/pchekov/pchekovConfig.cmake \
         lib/cmake/pchekov/pchekovConfigVersion.cmake; do
  [[ -e "$prefix/$f" ]] || fail "the install has no $f"
done
[[ ! -e "$prefix/include/pchekov/experiment.h" ]] || fail "the study's experiment.h was installed"

# from here on nothing may see the source tree or its environment
cd "$tmp"
unset PCHEKOV_DATA_DIR PCHEKOV_CACHE_DIR
export HOME="$tmp/home" XDG_CACHE_HOME="$tmp/home/.cache"

echo "test_install: building examples/cpp against the install"
cp -r "$root/examples/cpp" "$tmp/example"
cmake -S "$tmp/example" -B "$tmp/example-build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE=Release >"$tmp/example.log" 2>&1 &&
  cmake --build "$tmp/example-build" -j 2 >>"$tmp/example.log" 2>&1 ||
  { cat "$tmp/example.log" >&2; fail "building examples/cpp against the install failed (above)"; }

"$prefix/bin/pchekov" --help >"$tmp/help.txt" || fail "the installed pchekov --help failed"
grep -q "plan" "$tmp/help.txt" || fail "the installed pchekov --help lists no plan command"
"$prefix/bin/pchekov" check --scene pole >/dev/null ||
  fail "the installed pchekov cannot check the installed pole scene"
# the folder it searches for scene names is the prefix's
searched="$("$prefix/bin/pchekov" check --scene nope 2>&1 || true)"
[[ "$searched" == *"in $prefix/share/pchekov/scenes ("* ]] ||
  fail "the installed pchekov looks for scenes outside the prefix: $searched"

echo "test_install: running the example (300-milestone roadmap)"
mkdir "$tmp/run" && cd "$tmp/run"
start=$SECONDS
"$tmp/example-build/pchekov_example" 300 | tee "$tmp/example.out" || fail "the example failed"
grep -q "^scene $prefix/share/pchekov/scenes/tabletop_pole.xml$" "$tmp/example.out" ||
  fail "the example did not load the installed pole scene"
grep -q "continuous-time collision rate [0-9]*/100" "$tmp/example.out" ||
  fail "the example printed no collision rate of 100 runs"
echo "test_install: ok (example $((SECONDS - start)) s)"

echo "test_install: the installed Python module (/usr/bin/python3, the example's roadmap)"
pydir=("$prefix"/lib/python3*/dist-packages)
[[ -f "${pydir[0]}/pchekov/__init__.py" ]] ||
  fail "the install has no Python package at lib/python3*/dist-packages/pchekov"
start=$SECONDS
PYTHONPATH="${pydir[0]}" /usr/bin/python3 - "$prefix" >"$tmp/python.out" 2>&1 <<'EOF' ||
import sys
import pchekov

prefix = sys.argv[1]
# the package, its library (found through the extension's RPATH) and the data are the prefix's
assert pchekov.__file__.startswith(prefix + "/"), pchekov.__file__
assert pchekov.data_dir() == prefix + "/share/pchekov", pchekov.data_dir()
robot = pchekov.load_scene("pole")
assert robot.scene_path == prefix + "/share/pchekov/scenes/tabletop_pole.xml", robot.scene_path
planner = pchekov.Planner(robot, roadmap_nodes=300, cache_dir="cache")
assert planner.roadmap_size == 300
plan = planner.plan([0.8027, -0.0634, 0.7065, 0.7107, -0.9147, 1.5849, 1.7521],
                    [0.0057, -0.4797, 0.6632, 2.0089, -1.6010, 0.8813, 1.1445])
assert plan.succeeded, plan.message
batch = pchekov.execute(robot, plan, runs=5)
print("python: %s plan, risk %.4f, %d/5 runs collide" % (plan.planner, plan.total_risk,
                                                          batch.continuous.collisions))
EOF
  { cat "$tmp/python.out" >&2; fail "the installed Python module failed (above)"; }
cat "$tmp/python.out"
echo "test_install: ok (Python $((SECONDS - start)) s)"
