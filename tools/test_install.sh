#!/usr/bin/env bash
# The installed package, as a user gets it: installs build/ into a temporary prefix, builds
# examples/cpp against it from an empty temporary folder (find_package(pchekov)), runs the
# example there (a 300-milestone roadmap, so that the step stays short) and the installed
# program's --help. Nothing it runs may read the source or build tree: data come from the
# prefix. Needs a built build/ (tools/build.sh; PCHEKOV_BUILD names another build folder);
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
