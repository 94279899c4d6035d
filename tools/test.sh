#!/usr/bin/env bash
# The README's test command: installs what is missing, builds, runs the whole suite (ctest, then
# the Python module's pytest suite with Debian's /usr/bin/python3), then installs the build into
# a temporary prefix and builds and runs examples/cpp and the Python module against it
# (tools/test_install.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# in-tree runs keep the roadmap cache in the repository's cache/ (git-ignored)
export PCHEKOV_CACHE_DIR="${PCHEKOV_CACHE_DIR:-$root/cache}"
"$root/tools/build.sh"
(cd "$root/build" && ctest --output-on-failure -j "$(nproc)" "$@")
(cd "$root" && PYTHONPATH="$root/build/python" /usr/bin/python3 -m pytest -q -p no:cacheprovider \
  python/tests)
"$root/tools/test_install.sh"
