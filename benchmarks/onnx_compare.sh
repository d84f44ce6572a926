#!/usr/bin/env bash
# The ONNX export in onnxruntime (npm's onnxruntime-node, CPU) against the C++
# runtime (calib/runtime.hpp) on the same N detections, side by side in one
# run: medians of REPEATS passes over all N rows, their ratio, for a few
# calibrators fitted here (class-wise DA-TS, DA-IR, HB global, regression
# DA-TS class-wise). onnxruntime runs with one intra-op thread (the runtime
# is single-threaded) and with its default (every core).
#   bash benchmarks/onnx_compare.sh [N=1000000] [REPEATS=7]
# Needs the build of the tests (build/bin/calib, calib_runtime_throughput)
# and installs onnxruntime-node as tests/onnx does. Writes into
# build/bench-onnx/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
n=${1:-1000000}
repeats=${2:-7}
work=$build/bench-onnx
calib=$build/bin/calib
python=/usr/bin/python3
mkdir -p "$work"
cd "$work"
bash "$root/tests/onnx/install_onnxruntime.sh" "$build/tests/tmp/onnx/node"
export NODE_PATH=$build/tests/tmp/onnx/node/node_modules

[ -f data/val.h5 ] || "$calib" synth --out data --samples 600 --shift-samples 10 --seed 11 >/dev/null
cases="cls:DA-TS:classwise cls:DA-IR:classwise cls:HB:global reg:DA-TS:classwise"
for c in $cases; do
  IFS=: read -r task method scope <<<"$c"
  id=$task-$method-$scope
  [ -f "$id.json" ] || "$calib" fit --data data/val.h5 --task "$task" --method "$method" --scope "$scope" \
    --thresholds 0.3 --fitter "$([ "$task" = cls ] && [ "$method" != DA-IR ] && [ "$method" != HB ] && echo ceres || echo de)" \
    --quiet --out "$id.json"
  for precision in float32 float64; do
    "$calib" export --artefact "$id.json" --format onnx --threshold 0.3 --precision "$precision" \
      --out "$id.$precision.onnx" >/dev/null
  done
done

# N rows tiled from the split's detections, as float32 inputs (int64 label).
"$python" - "$n" <<'PY'
import sys, h5py, numpy as np
n = int(sys.argv[1])
with h5py.File("data/val.h5") as h:
    d = h["detections"]
    cols = {"logit": d["logit"][:], "label": d["label"][:].astype(np.int64), "density": d["density"][:],
            "ego_dist": d["ego_dist"][:], "var": d["var"][:]}
reps = -(-n // len(cols["label"]))
for name, v in cols.items():
    tiled = np.concatenate([v] * reps)[:n]
    tiled = tiled.astype(np.int64 if name == "label" else np.float32)
    tiled.tofile(f"{name}.bin")
PY

"$python" - "$n" "$repeats" "$cases" "$root/tests/onnx/run_models.js" "$build/bin/calib_runtime_throughput" <<'PY'
import json, os, statistics, subprocess, sys
n, repeats, cases, runner, runtime = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3].split(), sys.argv[4], sys.argv[5]
import onnx
rows = []
for case in cases:
    task, method, scope = case.split(":")
    ident = f"{task}-{method}-{scope}"
    jobs = []
    for precision in ("float32", "float64"):
        model = f"{ident}.{precision}.onnx"
        names = [i.name for i in onnx.load(model).graph.input]
        inputs = {k: {"file": f"{k}.bin", "dtype": "int64" if k == "label" else "float32",
                      "shape": [n, 7] if k == "var" else [n]} for k in names}
        for threads in (1, 0):
            jobs.append({"model": model, "inputs": inputs, "repeats": repeats, "threads": threads,
                         "outputs": {}, "label": f"onnxruntime {precision}, {threads or 'all'} thread(s)"})
    with open(f"{ident}.jobs.json", "w") as f:
        json.dump(jobs, f)
    # In turn: the runtime, onnxruntime, the runtime again (the machine is shared).
    def cpp():
        out = subprocess.run([runtime, f"{ident}.json", "0.3", str(repeats), str(n), "."], check=True,
                             capture_output=True, text=True).stdout
        return json.loads(out)["seconds"]
    first = cpp()
    ort = [json.loads(l)["seconds"] for l in subprocess.run(["node", runner, f"{ident}.jobs.json"], check=True,
                                                             capture_output=True, text=True).stdout.splitlines()]
    runtime_median = statistics.median(first + cpp())
    rows.append((ident, runtime_median, [(j["label"], statistics.median(s)) for j, s in zip(jobs, ort)]))
print(f"{n} detections, median of {repeats} passes (runtime: 2 x {repeats}); machine shared")
print("| calibrator | C++ runtime | " + " | ".join(l for l, _ in rows[0][2]) + " |")
print("|---|---:|" + "---:|" * len(rows[0][2]))
for ident, base, ort in rows:
    cells = " | ".join(f"{s * 1e3:.1f} ms ({s / base:.2f}x)" for _, s in ort)
    print(f"| {ident} | {base * 1e3:.1f} ms ({n / base / 1e6:.0f} M/s) | {cells} |")
PY
