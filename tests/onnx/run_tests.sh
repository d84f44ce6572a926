#!/usr/bin/env bash
# ctest onnx_export: the ONNX exports checked with onnx.checker and run in
# onnxruntime (tests/onnx/test_onnx_export.py).
# usage: run_tests.sh CALIB_BINARY DEPLOY_FIXTURES_DIR WORK_DIR
# onnxruntime is npm's onnxruntime-node at the version package.json and
# package-lock.json pin, installed into WORK_DIR/node the first time
# (install_onnxruntime.sh). Exits 77 (ctest: skipped), saying why, where
# node, npm or Debian's python3-onnx is missing or npm cannot install it.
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
status=0
reason=$(bash "$here/install_onnxruntime.sh" "$node_dir" 2>&1) || status=$?
[ "$status" -eq 0 ] || { [ "$status" -eq 77 ] && skip "$reason"; echo "$reason" >&2; exit "$status"; }

export CALIB_BINARY=$calib CALIB_DEPLOY_DIR=$fixtures CALIB_ONNX_NODE_DIR=$node_dir CALIB_TEST_TMP=$work
rm -rf "$work/onnx_export"
exec "$python" -m pytest -q -p no:cacheprovider "$here/test_onnx_export.py"
