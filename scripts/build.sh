#!/usr/bin/env bash
# Installs what is missing, configures and builds calib into build/ (or
# $CALIB_BUILD_DIR). Warnings are errors when CI=true or CALIB_WERROR=ON.
# Extra arguments go to cmake's configure step; $CALIB_BUILD_TARGETS, when
# set, limits the build to those targets.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
bash "$root/scripts/install-deps.sh"
werror=${CALIB_WERROR:-OFF}
[ "${CI:-}" = "true" ] && werror=ON
# ccache, when installed, makes rebuilds (and the sanitizer build of
# scripts/test.sh) cheap; without it nothing changes.
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCALIB_WERROR="$werror" "${launcher[@]}" "$@" >/dev/null
cmake --build "$build" -j "$(nproc)" ${CALIB_BUILD_TARGETS:+--target $CALIB_BUILD_TARGETS}
