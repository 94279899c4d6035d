#!/usr/bin/env bash
# The README's test command: installs what is missing, builds, runs the whole suite, then
# installs the build into a temporary prefix and builds and runs examples/cpp against it
# (tools/test_install.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# in-tree runs keep the roadmap cache in the repository's cache/ (git-ignored)
export PCHEKOV_CACHE_DIR="${PCHEKOV_CACHE_DIR:-$root/cache}"
"$root/tools/build.sh"
(cd "$root/build" && ctest --output-on-failure -j "$(nproc)" "$@")
"$root/tools/test_install.sh"
