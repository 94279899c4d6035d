#!/usr/bin/env bash
# The uncertain-pole experiment: on the pole scene with the pole's position
# known to 1 cm (scenes/tabletop_pole_uncertain.xml), p-Chekov plans each query with the
# obstacle model and without it (--nominal-obstacles), both plans are executed under the
# uncertain pole (one pole draw per run), and the two are printed side by side.
# Usage: tools/uncertain_pole.sh [--queries N] [--runs R] [--out DIR]
#   (defaults: the first 5 queries of results/pole_paper/queries.json, 100 runs, a temporary
#   folder). Needs build/pchekov and python3.
set -euo pipefail
queries=5
runs=100
out=""
while [[ "${1:-}" == --* ]]; do
  case "$1" in
    --queries) queries="${2:?--queries needs a count}"; shift 2 ;;
    --runs) runs="${2:?--runs needs a count}"; shift 2 ;;
    --out) out="${2:?--out needs a folder}"; shift 2 ;;
    *) echo "uncertain_pole.sh: unknown option $1 (--queries, --runs, --out)" >&2; exit 1 ;;
  esac
done
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PCHEKOV_CACHE_DIR="${PCHEKOV_CACHE_DIR:-$root/cache}"
cli="$root/build/pchekov"
scene="$root/scenes/tabletop_pole_uncertain.xml"
source_queries="$root/results/pole_paper/queries.json"
if [[ -z "$out" ]]; then out="$(mktemp -d)"; trap 'rm -rf "$out"' EXIT; fi
mkdir -p "$out"
field() { python3 -c "import json,sys; print(','.join(map(str, json.load(open(sys.argv[1]))[int(sys.argv[2])][sys.argv[3]])))" "$source_queries" "$1" "$2"; }
rate() { python3 -c "import json,sys; r=json.load(open(sys.argv[1]))['summary']['continuous_collision_rate']; print('%d/%d' % (r['collisions'], r['runs']))" "$1"; }
# the plan's segment sum / whole-motion estimate / p-Chekov's status
risk() { python3 -c "import json,sys; p=json.load(open(sys.argv[1])); t=p.get('trajectory_risk', {}).get('estimate', float('nan')); print('%.3f/%.3f/%s' % (p['total_risk'], t, p['pchekov_status'].replace(' ', '_')))" "$1"; }
echo "each side: union sum / whole-motion estimate / status, then the measured rate under the uncertain pole"
printf '%-6s %-44s %-44s\n' query "with the obstacle model" "without (--nominal-obstacles)"
for i in $(seq 0 $((queries - 1))); do
  row="$i"
  for model in with without; do
    plan="$out/plan_${i}_$model.json"; exec="$out/exec_${i}_$model.json"
    flag=""; [[ $model == without ]] && flag="--nominal-obstacles"
    if "$cli" plan --scene "$scene" $flag --threads 1 --start "$(field $i start)" \
        --goal "$(field $i goal)" --out "$plan" >/dev/null 2>&1 || [[ -f "$plan" ]]; then
      "$cli" execute --plan "$plan" --runs "$runs" --seed 1 --out "$exec" >/dev/null 2>&1 \
        && row="$row $(risk "$plan") $(rate "$exec")" || row="$row - -"
    else
      row="$row - -"
    fi
  done
  read -r q a b c d <<<"$row"
  printf '%-6s %-44s %-44s\n' "$q" "$a  $b" "$c  $d"
done
