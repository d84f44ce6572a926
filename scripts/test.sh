#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite (Catch2 through ctest).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
bash "$root/scripts/build.sh"
cd "$build"
ctest --output-on-failure -j "$(nproc)"
