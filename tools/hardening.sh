#!/usr/bin/env bash
# Hardening checks, each in its own build folder, one build at a time:
#   static  no exit()/abort() in the library (source grep and the library's symbols), no
#           robot's joint, site or geom names in the code (scenes declare them), and includes
#           that point down the layers only (tools/check_layers.py, docs/architecture.md)
#   asan    the whole suite under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/)
#   tsan    the threaded tests under ThreadSanitizer (build-tsan/; TSAN_TESTS below)
#   leak    a plan, execute and render cycle under LeakSanitizer (tools/leak_check.sh)
#   fuzz    every libFuzzer target for PCHEKOV_FUZZ_SECONDS (default 60) each (tools/fuzz.sh)
#
#   tools/hardening.sh               all steps, in the order above
#   tools/hardening.sh asan leak     some of them
#
# Prints each step's time; exits non-zero at the first failing step. PCHEKOV_JOBS sets the build
# parallelism (default 2). Sanitizer suppressions live in tools/sanitizers/, each with its reason.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
jobs="${PCHEKOV_JOBS:-2}"
steps=("$@")
(( ${#steps[@]} > 0 )) || steps=(static asan tsan leak fuzz)

# every test that runs code on several threads: the collision checker's mjData pool (TrajOpt on
# two threads, roadmap builds and queries), risk estimation's ParallelFor, the executor's run
# batches (library and CLI), validation's batches, the experiment, and the tests' own threads
TSAN_TESTS='^(ParallelFor\..*|Termination\.CopiesShareTheCancellation|Context\.RiskAndExecutionThrowWhenStopped|RiskProbeTest\.(ResultDoesNotDependOnThreads|SegmentRiskBoundsWaypointsAndMatchesAnEdgeReference)|Executor\.SameSeedSameRunsWhateverTheThreadCount|ExecuteCommand\..*|Validation\.PredictedAndEmpiricalCovariancesAgree|TrajOpt\.ConcurrentSolvesOnOneCheckerMatchSequentialOnes|RoadmapTest\.(QueryIsThreadSafe|BuildIsDeterministic|PrmAndLazyPrmGiveTheSameGraph)|AtomicWrite\.ConcurrentWriters.*|MujocoLog\..*|ExperimentSmoke\.WritesRecordsSummaryAndPlots)$'

# the test files the TSan binary is built from (the threaded tests above live in these)
TSAN_TEST_FILES='parallel;context;risk;executor;execution_io;validation;trajopt;roadmap;atomic_write;mujoco_log;experiment'

configure_and_build() {  # folder sanitizers [test files]
  local dir="$1" sanitize="$2" files="${3:-}"
  local existing=()
  if [[ -n "$files" ]]; then  # only those that exist in this tree
    local f
    IFS=';' read -ra want <<<"$files"
    for f in "${want[@]}"; do [[ -f "$root/tests/${f}_test.cc" ]] && existing+=("$f"); done
    files="$(IFS=';'; echo "${existing[*]}")"
  fi
  # -O1 -g1: sanitizer builds compile faster and keep usable stack traces
  cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1" \
    -DPCHEKOV_SANITIZE="$sanitize" "-DPCHEKOV_TEST_FILES=$files" >/dev/null
  cmake --build "$dir" -j "$jobs"
}

sanitizer_reports() {  # ctest log: fail on any sanitizer report, also from CLI child processes
  if grep -n "ERROR: AddressSanitizer\|ERROR: LeakSanitizer\|runtime error:\|WARNING: ThreadSanitizer" \
       "$1"; then
    echo "hardening: sanitizer reports above (full log: $1)" >&2
    return 1
  fi
}

step_static() {
  # the library must throw pchekov::Error, never end the process
  local f found=0
  for f in "$root"/src/*.cc "$root"/src/*.h "$root"/src/study/*.cc "$root"/include/pchekov/*.h; do
    # code only: // comments removed
    if sed 's://.*$::' "$f" |
         grep -nE '(^|[^_[:alnum:]])(std::)?(exit|_Exit|quick_exit|abort|terminate)[[:space:]]*\(' |
         sed "s|^|$f:|"; then
      found=1
    fi
  done
  if (( found )); then
    echo "hardening: the library calls exit/abort (above)" >&2
    return 1
  fi
  local lib="$root/build/lib/libpchekov.so"
  if [[ -f "$lib" ]]; then
    if nm -D -A --undefined-only "$lib" |
         grep -wE 'U (exit|_exit|_Exit|quick_exit|abort)(@[[:alnum:]_.]+)?$'; then
      echo "hardening: $lib references exit/abort (above)" >&2
      return 1
    fi
  fi
  echo "hardening: no exit/abort in src/ and include/ (nor in build/lib/libpchekov.so when built)"
  # the code knows no robot: Baxter's and the iiwa's joint, site and geom names live in models/
  # and scenes/ only (docs/scenes.md)
  if grep -rnE '"(right|left)_[a-z0-9_]+"|_gripper"|"iiwa_[a-z0-9_]+"|mjOBJ_(GEOM|JOINT|SITE|BODY), *"' \
       "$root/src" "$root/include" "$root/tools/cli" "$root/tools/bench" "$root/python/src"; then
    echo "hardening: the code names a robot's joint, site or geom (above); declare it in the scene" >&2
    return 1
  fi
  echo "hardening: no robot's joint, site or geom names in src/, include/, tools/ and python/src/"
  # layers point down (docs/architecture.md)
  python3 "$root/tools/check_layers.py" "$root"
}

step_asan() {
  configure_and_build "$root/build-asan" address,undefined
  local log="$root/build-asan/ctest.log"
  (
    cd "$root/build-asan"
    ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:detect_stack_use_after_return=1" \
    LSAN_OPTIONS="suppressions=$root/tools/sanitizers/lsan.supp" \
    UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
      ctest --output-on-failure -j "$jobs" --timeout 1500
  ) 2>&1 | tee "$log" | tail -25
  [[ ${PIPESTATUS[0]} == 0 ]] || return 1
  sanitizer_reports "$log"
}

step_tsan() {
  configure_and_build "$root/build-tsan" thread "$TSAN_TEST_FILES"
  local log="$root/build-tsan/ctest.log"
  (
    cd "$root/build-tsan"
    TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$root/tools/sanitizers/tsan.supp" \
      ctest --output-on-failure -j "$jobs" --timeout 1500 -R "$TSAN_TESTS"
  ) 2>&1 | tee "$log" | tail -25
  [[ ${PIPESTATUS[0]} == 0 ]] || return 1
  sanitizer_reports "$log"
}

step_leak() { "$root/tools/leak_check.sh"; }

step_fuzz() { PCHEKOV_JOBS="$jobs" "$root/tools/fuzz.sh" "${PCHEKOV_FUZZ_SECONDS:-60}"; }

"$root/tools/setup.sh"
summary=()
for s in "${steps[@]}"; do
  declare -F "step_$s" >/dev/null || { echo "hardening: unknown step '$s'" >&2; exit 2; }
  echo "=== hardening: $s"
  start=$SECONDS
  if ! "step_$s"; then
    echo "hardening: step '$s' FAILED after $((SECONDS - start)) s" >&2
    exit 1
  fi
  summary+=("$s $((SECONDS - start)) s")
  echo "=== hardening: $s passed in $((SECONDS - start)) s"
done
printf 'hardening: passed: %s\n' "$(IFS=,; echo "${summary[*]}")"
