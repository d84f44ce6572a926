#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite (Catch2, the report in headless
# Chromium, through ctest); installs the test-only packages first.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
bash "$root/scripts/build.sh" --all
cd "$build"
ctest --output-on-failure -j "$(nproc)"
