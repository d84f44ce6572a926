#!/usr/bin/env bash
# ctest onnx_export: the ONNX exports checked with onnx.checker and run in
# onnxruntime (tests/onnx/test_onnx_export.py).
# usage: run_tests.sh CALIB_BINARY DEPLOY_FIXTURES_DIR WORK_DIR
# onnxruntime is npm's onnxruntime-node at the version package.json and
# package-lock.json pin, installed into WORK_DIR/node the first time
# (`npm ci --ignore-scripts`: its CPU library ships inside the package, so no
# install script has to download anything). Exits 77 (ctest: skipped), saying
# why, where node, npm or Debian's python3-onnx is missing or npm cannot
# install the package.
set -euo pipefail
calib=$1
fixtures=$2
work=$3
here=$(cd "$(dirname "$0")" && pwd)
python=/usr/bin/python3
skip() { echo "onnx_export: SKIPPED: $*" >&2; exit 77; }

command -v node >/dev/null 2>&1 || skip "node is not installed (bash scripts/install-deps.sh --test installs nodejs and npm)"
"$python" -c "import onnx, h5py, numpy, pytest" 2>/dev/null ||
  skip "$python cannot import onnx, h5py, numpy and pytest (bash scripts/install-deps.sh --test installs python3-onnx)"

node_dir=$work/node
version=$(sed -n 's/.*"onnxruntime-node": "\([^"]*\)".*/\1/p' "$here/package.json")
installed=$(sed -n 's/^  "version": "\([^"]*\)".*/\1/p' "$node_dir/node_modules/onnxruntime-node/package.json" 2>/dev/null || true)
if [ "$installed" != "$version" ]; then
  command -v npm >/dev/null 2>&1 || skip "npm is not installed (bash scripts/install-deps.sh --test installs it)"
  rm -rf "$node_dir"
  mkdir -p "$node_dir"
  cp "$here/package.json" "$here/package-lock.json" "$node_dir/"
  echo "onnx_export: installing onnxruntime-node $version into $node_dir"
  if ! (cd "$node_dir" && npm ci --ignore-scripts --no-audit --no-fund >npm.log 2>&1); then
    tail -5 "$node_dir/npm.log" >&2
    rm -rf "$node_dir/node_modules"
    skip "npm could not install onnxruntime-node $version (no registry access?); log: $node_dir/npm.log"
  fi
fi

export CALIB_BINARY=$calib CALIB_DEPLOY_DIR=$fixtures CALIB_ONNX_NODE_DIR=$node_dir CALIB_TEST_TMP=$work
rm -rf "$work/onnx_export"
exec "$python" -m pytest -q -p no:cacheprovider "$here/test_onnx_export.py"
