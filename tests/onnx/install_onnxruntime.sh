#!/usr/bin/env bash
# Installs npm's onnxruntime-node at the version package.json and
# package-lock.json pin into DIR/node_modules, unless it is there already
# (`npm ci --ignore-scripts`: the CPU library ships inside the package, so
# no install script has to download anything).
# usage: install_onnxruntime.sh DIR
# Exits 77, saying why, where npm is missing or cannot install it.
set -euo pipefail
node_dir=$1
here=$(cd "$(dirname "$0")" && pwd)
version=$(sed -n 's/.*"onnxruntime-node": "\([^"]*\)".*/\1/p' "$here/package.json")
installed=$(sed -n 's/^  "version": "\([^"]*\)".*/\1/p' "$node_dir/node_modules/onnxruntime-node/package.json" 2>/dev/null || true)
[ "$installed" = "$version" ] && exit 0
if ! command -v npm >/dev/null 2>&1; then
  echo "npm is not installed (bash scripts/install-deps.sh --test installs it)" >&2
  exit 77
fi
rm -rf "$node_dir"
mkdir -p "$node_dir"
cp "$here/package.json" "$here/package-lock.json" "$node_dir/"
echo "installing onnxruntime-node $version into $node_dir" >&2
if ! (cd "$node_dir" && npm ci --ignore-scripts --no-audit --no-fund >npm.log 2>&1); then
  tail -5 "$node_dir/npm.log" >&2
  rm -rf "$node_dir/node_modules"
  echo "npm could not install onnxruntime-node $version (no registry access?); log: $node_dir/npm.log" >&2
  exit 77
fi
