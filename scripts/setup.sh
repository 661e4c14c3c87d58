#!/usr/bin/env bash
# Idempotent set-up on Debian 12: installs the Debian packages demcal needs, then configures and
# builds Release into build/ (Open MPI for `--executor mpi`, docs/cluster.md; the build works
# without it). Safe to run again; it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(build-essential cmake ninja-build git pkg-config libeigen3-dev libnlopt-dev
  libnlopt-cxx-dev coinor-libipopt-dev libsqlite3-dev sqlite3 nlohmann-json3-dev catch2
  clang-format openmpi-bin libopenmpi-dev)
# Peers for the side-by-side benchmarks (bench/); optional for building and testing.
if [ "${DEMCAL_WITH_PEERS:-0}" = "1" ]; then PACKAGES+=(liggghts); fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

BUILD_DIR="${DEMCAL_BUILD_DIR:-build}"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release ${DEMCAL_CMAKE_ARGS:-} >/dev/null
cmake --build "$BUILD_DIR" -j "$(nproc)"
