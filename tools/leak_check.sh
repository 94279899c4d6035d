#!/usr/bin/env bash
# Leak check of one plan, execute and render cycle: runs build-asan/pchekov (ASan + UBSan, whose
# LeakSanitizer reports every block still unreachable at exit) on a small deterministic plan in
# the pole scene, 4 noisy executions on 2 threads and a 3-frame render (PNG frames and MP4).
# Any leak or sanitizer report fails the step. Needs tools/hardening.sh's ASan build (or
# PCHEKOV_ASAN_BUILD). Leaks inside third-party libraries are suppressed only with a reason, in
# tools/sanitizers/lsan.supp.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PCHEKOV_ASAN_BUILD:-$root/build-asan}"
cli="$build/pchekov"
[[ -x "$cli" ]] || { echo "leak check: no $cli (build it with tools/hardening.sh asan)" >&2; exit 1; }
work="$build/leak_check"
rm -rf "$work/out"
mkdir -p "$work/out" "$work/cache"

export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:exitcode=23"
export LSAN_OPTIONS="suppressions=$root/tools/sanitizers/lsan.supp:print_suppressions=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"

step() {
  local name="$1"
  shift
  local start=$SECONDS
  if ! "$cli" "$@" >"$work/out/$name.out" 2>"$work/out/$name.err"; then
    echo "leak check: '$name' failed (exit code 23 is a leak):" >&2
    tail -60 "$work/out/$name.err" >&2
    exit 1
  fi
  if grep -q "ERROR: \(Address\|Leak\)Sanitizer\|runtime error:" "$work/out/$name.err"; then
    echo "leak check: sanitizer report in '$name':" >&2
    cat "$work/out/$name.err" >&2
    exit 1
  fi
  echo "leak check: $name ok ($((SECONDS - start)) s)"
}

# a small roadmap keeps the first run short; it is cached in the build folder
# the demo's query (tools/demo.sh)
step plan plan --scene pole --deterministic --start "0.8027,-0.0634,0.7065,0.7107,-0.9147,1.5849,1.7521" \
  --goal "0.0057,-0.4797,0.6632,2.0089,-1.6010,0.8813,1.1445" \
  --roadmap-nodes 150 --cache-dir "$work/cache" --estimator mc --samples 32 --mode discrete \
  --threads 2 --out "$work/out/plan.json"
step execute execute --plan "$work/out/plan.json" --runs 4 --seed 1 --threads 2 \
  --out "$work/out/exec.json"
step render_png render --plan "$work/out/plan.json" --exec "$work/out/exec.json" \
  --width 160 --height 120 --fps 1 --hold 0 --out "$work/out/frames/"
step render_mp4 render --plan "$work/out/plan.json" --exec "$work/out/exec.json" \
  --width 160 --height 120 --fps 1 --hold 0 --out "$work/out/video.mp4"
step summary summary --plan "$work/out/plan.json" --exec "$work/out/exec.json"
echo "leak check: plan, execute, render and summary without leaks or sanitizer reports"
