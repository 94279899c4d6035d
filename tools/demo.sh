#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, then on the default scene
# (tabletop with pole) plans one query with p-Chekov and with deterministic Chekov, executes
# both 100 times in full MuJoCo dynamics under noise, prints them side by side, and renders the
# risk video and its still into renders/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# in-tree runs keep the roadmap cache in the repository's cache/ (git-ignored)
export PCHEKOV_CACHE_DIR="${PCHEKOV_CACHE_DIR:-$root/cache}"
"$root/tools/build.sh"
cli="$root/build/pchekov"
out="$root/renders"
mkdir -p "$out"

# from one side of the pole to the other (the README's example query)
start="0.8027,-0.0634,0.7065,0.7107,-0.9147,1.5849,1.7521"
goal="0.0057,-0.4797,0.6632,2.0089,-1.6010,0.8813,1.1445"

echo "== deterministic Chekov (builds and caches the scene's roadmap on first use)"
"$cli" plan --scene pole --deterministic --start "$start" --goal "$goal" \
  --out "$out/demo_chekov.json"
echo
echo "== p-Chekov, chance constraint 0.1 on the whole motion"
"$cli" plan --scene pole --chance 0.1 --start "$start" --goal "$goal" \
  --out "$out/demo_pchekov.json" || [[ $? == 5 ]]
echo
echo "== 100 noisy executions of each in full dynamics"
"$cli" execute --plan "$out/demo_chekov.json" --runs 100 --seed 1 --out "$out/demo_chekov_exec.json"
"$cli" execute --plan "$out/demo_pchekov.json" --runs 100 --seed 1 --out "$out/demo_pchekov_exec.json"
echo
echo "== side by side"
"$cli" summary --plan "$out/demo_chekov.json" --exec "$out/demo_chekov_exec.json" \
  --plan "$out/demo_pchekov.json" --exec "$out/demo_pchekov_exec.json"
echo
echo "== risk video (p-Chekov beside deterministic Chekov)"
"$cli" render --plan "$out/demo_pchekov.json" --exec "$out/demo_pchekov_exec.json" \
  --compare "$out/demo_chekov.json" --compare-exec "$out/demo_chekov_exec.json" \
  --width 960 --height 540 --fps 20 --out "$out/demo.mp4"
echo "wrote $out/demo.mp4 and $out/demo.png"
