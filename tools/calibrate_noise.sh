#!/usr/bin/env bash
# Noise calibration (README, Noise model): the continuous-time collision rate of deterministic
# Chekov plans over sampled pole-scene queries at one or more noise scales.
# Usage: tools/calibrate_noise.sh [--control-period S] [scale ...]   (default: 1; the control
# period as in pchekov plan, default 0). Needs build/pchekov and python3.
set -euo pipefail
period=0
if [[ "${1:-}" == "--control-period" ]]; then
  period="${2:?--control-period needs a value (s)}"
  shift 2
fi
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cli="$root/build/pchekov"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$cli" queries --scene pole --count 10 --seed 11 --out "$work/queries.json" >/dev/null
field() { python3 -c "import json,sys; print(','.join(map(str, json.load(open(sys.argv[1]))[int(sys.argv[2])][sys.argv[3]])))" "$work/queries.json" "$1" "$2"; }
for scale in "${@:-1}"; do
  total=0; count=0
  for i in $(seq 0 9); do
    plan="$work/plan_$i.json"; exec="$work/exec_$i.json"
    "$cli" plan --scene pole --deterministic --estimator mc --samples 32 --noise-scale "$scale" \
      --control-period "$period" --start "$(field $i start)" --goal "$(field $i goal)" \
      --out "$plan" >/dev/null || continue
    "$cli" execute --plan "$plan" --runs 100 --seed 1 --out "$exec" >/dev/null 2>&1
    rate=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['summary']['continuous_collision_rate']['rate'])" "$exec")
    echo "scale $scale query $i: continuous collision rate $rate"
    total=$(python3 -c "print($total + $rate)"); count=$((count + 1))
  done
  python3 -c "print('scale $scale, control period $period s: mean continuous collision rate %.3f over $count plans' % ($total / max($count, 1)))"
done
