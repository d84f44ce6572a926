#!/usr/bin/env bash
# Installs what is missing, configures and builds calib into build/ (or
# $CALIB_BUILD_DIR). Without arguments it builds only the `calib` program (what
# the main job runs); with --all also the tests, benchmarks and the Python
# package (the test command). Further arguments go to cmake's configure step;
# $CALIB_BUILD_TARGETS, when set, limits an --all build to those targets.
# Warnings are errors when CI=true or CALIB_WERROR=ON.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
all=false
if [ "${1:-}" = "--all" ]; then
  all=true
  shift
fi
werror=${CALIB_WERROR:-OFF}
[ "${CI:-}" = "true" ] && werror=ON
# ccache, when installed, makes rebuilds (and the sanitizer build of
# scripts/test.sh) cheap; without it nothing changes.
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
if $all; then
  bash "$root/scripts/install-deps.sh" --test
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCALIB_WERROR="$werror" \
    -DCALIB_BUILD_TESTS=ON -DCALIB_BUILD_BENCHMARKS=ON "${launcher[@]}" "$@" >/dev/null
  cmake --build "$build" -j "$(nproc)" ${CALIB_BUILD_TARGETS:+--target $CALIB_BUILD_TARGETS}
else
  bash "$root/scripts/install-deps.sh"
  # A first configure leaves the tests out (their packages may be missing); a
  # folder the test command configured keeps its settings.
  tests=()
  [ -f "$build/CMakeCache.txt" ] || tests=(-DCALIB_BUILD_TESTS=OFF -DCALIB_BUILD_BENCHMARKS=OFF)
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCALIB_WERROR="$werror" \
    "${launcher[@]}" "${tests[@]}" "$@" >/dev/null
  cmake --build "$build" -j "$(nproc)" --target calib
fi
