#!/usr/bin/env bash
# Installs the Debian 12 packages pchekov needs, only those that are missing.
# Idempotent; runs apt-get as root, or through sudo.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libmujoco-dev libqhull-dev libeigen3-dev libompl-dev coinor-libipopt-dev liburdfdom-dev
  libosmesa6-dev libpng-dev libgtest-dev libspdlog-dev nlohmann-json3-dev libcli11-dev
  liblapack-dev libblas-dev libboost-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev libode-dev
  ffmpeg
)
packages+=(libopenmpi-dev openmpi-bin gnuplot-nox)  # experiment: MPI scale-out, plots
packages+=(python3)  # tools/compare_runs.py and its test
packages+=(pybind11-dev python3-numpy python3-pytest)  # the Python module (python/) and its tests
packages+=(clang libclang-rt-14-dev)  # hardening: clang and libFuzzer for tools/fuzz.sh (gcc brings ASan, UBSan, TSan)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done
if (( ${#missing[@]} == 0 )); then
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
if (( EUID == 0 )); then
  sudo=()
elif command -v sudo >/dev/null; then
  sudo=(sudo)
else
  echo "setup: need root or sudo to install: ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
