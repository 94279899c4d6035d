#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/*_fuzz.cc, clang, ASan + UBSan) in build-fuzz/ and runs
# each for SECONDS (default 60) from its committed seed corpus tests/fuzz/corpus/<name>/.
#
#   tools/fuzz.sh [SECONDS] [TARGET...]      e.g. tools/fuzz.sh 300 plan_json_fuzz
#
# New interesting inputs go to build-fuzz/corpus/<name>/ (not committed), crashes to
# build-fuzz/artifacts/. Exits 1 when any target crashed; each crash should become a case in
# tests/fuzz_regression_test.cc. PCHEKOV_FUZZ_BUILD overrides the build folder.
# PCHEKOV_FUZZ_SEED (default 1) seeds libFuzzer's mutations, so that a run from the committed
# seeds (CI's, on a clean clone) explores the same inputs each time, as far as its time allows;
# PCHEKOV_FUZZ_SEED=0 lets libFuzzer pick a new seed (to explore further).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-60}"
shift || true
build="${PCHEKOV_FUZZ_BUILD:-$root/build-fuzz}"
jobs="${PCHEKOV_JOBS:-2}"

"$root/tools/setup.sh"
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1" \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DPCHEKOV_FUZZ=ON -DPCHEKOV_BUILD_TESTS=OFF >/dev/null
fi
cmake --build "$build" --target pchekov_fuzz -j "$jobs"

targets=("$@")
if (( ${#targets[@]} == 0 )); then
  for src in "$root"/tests/fuzz/*_fuzz.cc; do targets+=("$(basename "$src" .cc)"); done
fi

# ASan reports leaks too; UBSan stops at the first report (built with -fno-sanitize-recover)
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
mkdir -p "$build/artifacts"
failed=()
for t in "${targets[@]}"; do
  name="${t%_fuzz}"
  seeds="$root/tests/fuzz/corpus/$name"
  work="$build/corpus/$name"
  mkdir -p "$work"
  dict=()
  [[ -f "$root/tests/fuzz/$name.dict" ]] && dict=(-dict="$root/tests/fuzz/$name.dict")
  echo "fuzz: $t for ${seconds}s (seeds: ${seeds#"$root"/})"
  if "$build/$t" "$work" "$seeds" "${dict[@]}" -seed="${PCHEKOV_FUZZ_SEED:-1}" \
       -max_total_time="$seconds" -timeout=20 \
       -rss_limit_mb=2560 -max_len=16384 -print_final_stats=1 \
       -artifact_prefix="$build/artifacts/$t-" >"$build/$t.log" 2>&1; then
    grep -E "^stat::number_of_executed_units|^stat::new_units_added" "$build/$t.log" |
      tr '\n' ' ' | sed "s/^/fuzz: $t: /"
    echo
  else
    echo "fuzz: $t FAILED; log $build/$t.log, inputs:" >&2
    ls "$build/artifacts/$t-"* >&2 2>/dev/null || true
    tail -40 "$build/$t.log" >&2
    failed+=("$t")
  fi
done
if (( ${#failed[@]} > 0 )); then
  echo "fuzz: crashes in ${failed[*]}" >&2
  exit 1
fi
echo "fuzz: ${#targets[@]} targets, ${seconds}s each, no crash"
