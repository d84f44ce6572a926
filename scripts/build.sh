#!/usr/bin/env bash
# Installs what is missing, configures and builds calib into build/ (or
# $CALIB_BUILD_DIR). Warnings are errors when CI=true or CALIB_WERROR=ON.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
bash "$root/scripts/install-deps.sh"
werror=${CALIB_WERROR:-OFF}
[ "${CI:-}" = "true" ] && werror=ON
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCALIB_WERROR="$werror" >/dev/null
cmake --build "$build" -j "$(nproc)"
