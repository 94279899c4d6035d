#!/usr/bin/env bash
# Noise calibration (docs/scenes.md): the mean continuous-time collision rate of deterministic
# Chekov plans over 10 sampled queries of a scene, at one or more scales of the robot's declared
# noise model, each marked when it lies in the 20-45% band the noise models are calibrated to.
# Usage: tools/calibrate_noise.sh [--scene NAME] [--control-period S] [scale ...]
#   (defaults: the pole scene, period 0 as in pchekov plan, scale 1). Needs build/pchekov and
#   python3. A robot's pchekov:noise:* entries are its base values times the chosen scale.
set -euo pipefail
scene=pole
period=0
while [[ "${1:-}" == --* ]]; do
  case "$1" in
    --scene) scene="${2:?--scene needs a scene name or file}"; shift 2 ;;
    --control-period) period="${2:?--control-period needs a value (s)}"; shift 2 ;;
    *) echo "calibrate_noise.sh: unknown option $1 (--scene, --control-period)" >&2; exit 1 ;;
  esac
done
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# in-tree runs keep the roadmap cache in the repository's cache/ (git-ignored)
export PCHEKOV_CACHE_DIR="${PCHEKOV_CACHE_DIR:-$root/cache}"
cli="$root/build/pchekov"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$cli" queries --scene "$scene" --count 10 --seed 11 --out "$work/queries.json" >/dev/null
field() { python3 -c "import json,sys; print(','.join(map(str, json.load(open(sys.argv[1]))[int(sys.argv[2])][sys.argv[3]])))" "$work/queries.json" "$1" "$2"; }
for scale in "${@:-1}"; do
  total=0; count=0
  for i in $(seq 0 9); do
    plan="$work/plan_$i.json"; exec="$work/exec_$i.json"
    "$cli" plan --scene "$scene" --deterministic --estimator mc --samples 32 --noise-scale "$scale" \
      --control-period "$period" --start "$(field $i start)" --goal "$(field $i goal)" \
      --out "$plan" >/dev/null 2>&1 || continue
    "$cli" execute --plan "$plan" --runs 100 --seed 1 --out "$exec" >/dev/null 2>&1
    rate=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['summary']['continuous_collision_rate']['rate'])" "$exec")
    echo "scale $scale query $i: continuous collision rate $rate"
    total=$(python3 -c "print($total + $rate)"); count=$((count + 1))
  done
  python3 -c "
mean = $total / max($count, 1)
band = 'in' if 0.20 <= mean <= 0.45 else 'outside'
print('scene $scene, scale $scale, control period $period s: mean continuous collision rate %.3f over $count plans (%s the 20-45%% band)' % (mean, band))"
done
