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
echo "== collision benchmark"
"$cli" bench collision --scene pole
