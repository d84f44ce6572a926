#!/usr/bin/env bash
# Whole-job timings: calib synth, calib evaluate on the default validation
# split's test part, and the independent numpy/scipy reference
# (tests/golden/reference.py) on the same file. Prints medians of N runs and
# the reference/calib ratio, and checks that both report the same headline
# figures (relative 1e-9). Needs a built tree (scripts/build.sh) and, for the
# comparison, Debian's python3-numpy, -scipy, -h5py and -shapely.
# Usage: benchmarks/jobs.sh [RUNS]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
runs=${1:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# shellcheck source=benchmarks/lib.sh
source "$root/benchmarks/lib.sh"

echo "machine: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB; runs per job: $runs"
t_synth=$(median "$calib" synth --out "$work/data")
printf 'calib synth (val 6000 frames + 24 shifted x 1000)   median %6.2f s\n' "$t_synth"
t_eval=$(median "$calib" evaluate --data "$work/data/val.h5" --part test --no-curves --json "$work/calib.json")
printf 'calib evaluate val --part test (12 thresholds)      median %6.2f s\n' "$t_eval"
if /usr/bin/python3 -c 'import numpy, scipy, h5py, shapely' 2>/dev/null; then
  t_ref=$(median /usr/bin/python3 "$root/tests/golden/reference.py" "$work/data/val.h5" --part test)
  printf 'numpy/scipy reference, same job                    median %6.2f s\n' "$t_ref"
  printf 'ratio reference / calib: %.1fx\n' "$(echo "$t_ref / $t_eval" | bc -l)"
  /usr/bin/python3 "$root/tests/golden/reference.py" "$work/data/val.h5" --part test > "$work/ref.json"
  /usr/bin/python3 - "$work/calib.json" "$work/ref.json" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))["metrics"]
b = json.load(open(sys.argv[2]))["metrics"]
worst = max(abs(a[k] - b[k]) / max(1.0, abs(b[k])) for k in b)
print(f"headline agreement with the reference: max relative difference {worst:.1e}")
sys.exit(0 if worst <= 1e-9 else 1)
PY
else
  echo "reference skipped: python3-numpy, -scipy, -h5py or -shapely missing"
fi
