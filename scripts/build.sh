#!/usr/bin/env bash
# Installs what is missing, configures and builds calib into build/ (or
# $CALIB_BUILD_DIR). Without arguments it builds only the `calib` program (what
# the main job runs); with --all also the tests and benchmarks (the test
# command). Warnings are errors when CI=true or CALIB_WERROR=ON.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
case "${1:-}" in
  "") all=false ;;
  --all) all=true ;;
  *) echo "build.sh: unknown argument '$1'; use no argument (calib only) or --all (tests and benchmarks too)" >&2; exit 2 ;;
esac
werror=${CALIB_WERROR:-OFF}
[ "${CI:-}" = "true" ] && werror=ON
if $all; then
  bash "$root/scripts/install-deps.sh" --test
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCALIB_WERROR="$werror" \
    -DCALIB_BUILD_TESTS=ON -DCALIB_BUILD_BENCHMARKS=ON >/dev/null
  cmake --build "$build" -j "$(nproc)"
else
  bash "$root/scripts/install-deps.sh"
  # A first configure leaves the tests out (their packages may be missing); a
  # folder the test command configured keeps its settings.
  tests=()
  [ -f "$build/CMakeCache.txt" ] || tests=(-DCALIB_BUILD_TESTS=OFF -DCALIB_BUILD_BENCHMARKS=OFF)
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCALIB_WERROR="$werror" "${tests[@]}" >/dev/null
  cmake --build "$build" -j "$(nproc)" --target calib
fi
