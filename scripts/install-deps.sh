#!/usr/bin/env bash
# Installs calib's dependencies from Debian 12 packages: what the main job
# needs to build and run `calib`, and with --test also what the test command
# needs (Catch2, Google Benchmark, and Chromium for the report's browser test).
# Idempotent: packages already present are left alone, and nothing is fetched
# when all are installed. Runs as root, or through sudo when not root.
# With --fuzz: only what scripts/fuzz.sh adds (clang 14 and its libFuzzer
# runtime), so that a plain build never needs them.
set -euo pipefail

with_tests=false
fuzz=false
peers=false
case "${1:-}" in
  "") ;;
  --test) with_tests=true ;;
  --fuzz) fuzz=true ;;  # only what scripts/fuzz.sh adds: clang 14 and its libFuzzer runtime
  --peers) peers=true ;;  # only the density benchmarks' peers and fixture scripts (below)
  *) echo "install-deps: unknown argument '$1'; use no argument (main job), --test (test command), --fuzz (scripts/fuzz.sh) or --peers (density benchmarks and fixtures)" >&2; exit 2 ;;
esac

packages=(
  build-essential cmake pkg-config
  libeigen3-dev          # Eigen 3.4
  libnlopt-cxx-dev       # NLopt 2.7, C++ API (NLopt::nlopt_cxx)
  libceres-dev           # Ceres 2.1
  libboost-dev           # Boost.Math 1.74 (header-only)
  libhdf5-dev            # HDF5 1.10 with the C++ API
  libdeflate-dev         # libdeflate 1.14: inflates HDF5's deflate chunks
  zlib1g-dev             # zlib: HDF5's deflate on write
  nlohmann-json3-dev     # nlohmann-json 3.11
  libsimdjson-dev        # simdjson 3.0: the nuScenes JSON reader (On-Demand API)
  libcli11-dev           # CLI11 2.1
  libtbb-dev             # oneTBB 2021
  libxsimd-dev           # xsimd 8.1 (SIMD batches for the objective passes)
  libssl-dev             # OpenSSL 3 libcrypto: SHA-256 of inputs (SHA-NI at run time)
)
if $with_tests; then
  packages+=(
    catch2               # Catch2 2.13
    libbenchmark-dev     # Google Benchmark 1.7
    chromium             # headless rendering of the report (tests/browser/)
    python3-dev pybind11-dev python3-numpy  # the Python package (python/)
    python3-pytest python3-h5py             # its tests
    python3-onnx         # onnx 1.12: onnx.checker on the ONNX exports (tests/onnx)
    slurm-wlm munge      # a one-node SLURM cluster for the sharded sweep (tests/cluster)
    parallel             # GNU parallel, the other engine of tests/cluster
  )
  # npm installs onnxruntime-node for tests/onnx. A Node.js from elsewhere
  # (NodeSource's bundles npm) is kept: Debian's npm package would replace it.
  if ! command -v npm >/dev/null 2>&1; then
    packages+=(nodejs npm)
  fi
fi

if [ "${1:-}" = "--fuzz" ]; then
  packages=(clang-14 libclang-rt-14-dev)
fi

if $fuzz; then
  packages=(clang-14 libclang-rt-14-dev)
fi

# The density's peers: scikit-learn, scipy and PyTorch for
# benchmarks/density_compare.py and tests/golden/density/make_density_golden.py,
# libtorch's C++ API for benchmarks/density_flow_engines.cpp (built when found).
if $peers; then
  packages=(python3-sklearn python3-scipy python3-torch python3-h5py libtorch-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  SUDO=()
elif command -v sudo >/dev/null 2>&1; then
  SUDO=(sudo)
else
  echo "install-deps: need root or sudo to install: ${missing[*]}" >&2
  exit 1
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
