#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, and runs the demo on the
# default scene (tabletop with pole).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/tools/build.sh"
cli="$root/build/pchekov"

echo "== the home pose of the pole scene"
"$cli" check --scene pole
echo
echo "== the arm reaching through the table"
"$cli" check --scene pole --q "0.4308,0.2360,0,0.0780,0,1.3152,0.2076" || [[ $? == 3 ]]
echo
echo "== deterministic Chekov from one side of the pole to the other (builds the roadmap on first use)"
mkdir -p "$root/renders"
"$cli" plan --scene pole --deterministic \
  --start "0.8027,-0.0634,0.7065,0.7107,-0.9147,1.5849,1.7521" \
  --goal "0.0057,-0.4797,0.6632,2.0089,-1.6010,0.8813,1.1445" \
  --out "$root/renders/demo_plan.json"
echo
echo "== collision benchmark"
"$cli" bench collision --scene pole
