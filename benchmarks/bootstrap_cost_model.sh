#!/usr/bin/env bash
# The constants of the bootstrap's cost model (libcalib/src/bootstrap_cost.cpp,
# the sweep's order and time estimate): the CPU time (user + system) of
# `calib evaluate --part all --no-curves --json` on FILE without --bootstrap
# and with B1 and B2 resamples, for the uncalibrated detector alone and with a
# classification (TS) and a regression (TS) artefact fitted once on the
# file's calibration part. Runs in turn, medians of RUNS. Prints, per row
# (the detector) and per row and threshold (an artefact's own family, the
# detector's part taken off), the seconds of the statistics' build (the
# intercept) and of a resample (the slope), ready for bootstrap_cost.cpp.
# Usage: benchmarks/bootstrap_cost_model.sh FILE [RUNS] [WORKDIR]
#   B1 (50), B2 (500) the resamples; CALIB_BIN the binary.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
file=${1:?usage: bootstrap_cost_model.sh FILE [RUNS] [WORKDIR]}
runs=${2:-3}
# shellcheck source=benchmarks/lib.sh
source "$root/benchmarks/lib.sh"
work_dir "${3:-}"
b1=${B1:-50}
b2=${B2:-500}
thresholds=12  # the default grid, 0.05:0.60:0.05

echo "machine: $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg); runs: $runs; binary: $calib; file: $file"
"$calib" fit --data "$file" --task cls --method TS --scope global --out "$work/cls.json" >/dev/null
"$calib" fit --data "$file" --task reg --method TS --scope global --out "$work/reg.json" >/dev/null
rows=$(/usr/bin/python3 -c "import h5py,sys; print(h5py.File(sys.argv[1])['detections/logit'].size)" "$file")
for kind in none cls reg; do
  for b in 0 "$b1" "$b2"; do : >"$work/$kind.$b"; done
done
for _ in $(seq "$runs"); do
  for kind in none cls reg; do
    artefact=()
    [ "$kind" = none ] || artefact=(--artefact "$work/$kind.json")
    for b in 0 "$b1" "$b2"; do
      boot=()
      [ "$b" = 0 ] || boot=(--bootstrap "$b")
      /usr/bin/time -f '%U %S' -o "$work/cpu" "$calib" evaluate --data "$file" --part all --no-curves \
        --json "$work/out.json" "${artefact[@]}" "${boot[@]}" >/dev/null
      awk '{ print $1 + $2 }' "$work/cpu" >>"$work/$kind.$b"
    done
  done
done
med() { awk "$awk_median"'{ a[NR] = $1 } END { print median(a, NR) }' "$1"; }
declare -A t
for kind in none cls reg; do
  for b in 0 "$b1" "$b2"; do t[$kind.$b]=$(med "$work/$kind.$b"); done
  echo "$kind: CPU $(printf '%s s ' "${t[$kind.0]}" "${t[$kind.$b1]}" "${t[$kind.$b2]}")(no bootstrap, $b1, $b2 resamples)"
done
awk -v rows="$rows" -v th="$thresholds" -v b1="$b1" -v b2="$b2" \
  -v n0="${t[none.0]}" -v n1="${t[none.$b1]}" -v n2="${t[none.$b2]}" \
  -v c0="${t[cls.0]}" -v c1="${t[cls.$b1]}" -v c2="${t[cls.$b2]}" \
  -v r0="${t[reg.0]}" -v r1="${t[reg.$b1]}" -v r2="${t[reg.$b2]}" 'BEGIN {
  # The bootstrap of the detector: d(B) = t(B) - t(0) = build + B x slope.
  ns = (n2 - n1) / (b2 - b1); nb = (n1 - n0) - b1 * ns
  printf "%d rows, %d thresholds\n", rows, th
  printf "detector: build %.3g s a row, %.3g s a row and resample\n", nb / rows, ns / rows
  # An artefact: its evaluation bootstraps the detector too; take that off.
  split("cls reg", kinds, " ")
  v0["cls"] = c0; v1["cls"] = c1; v2["cls"] = c2; v0["reg"] = r0; v1["reg"] = r1; v2["reg"] = r2
  for (i = 1; i <= 2; ++i) {
    k = kinds[i]
    s = ((v2[k] - v1[k]) - (n2 - n1)) / (b2 - b1)
    b = ((v1[k] - v0[k]) - (n1 - n0)) - b1 * s
    printf "%s artefact: build %.3g s a row and threshold, %.3g s a row, threshold and resample\n", k, b / (rows * th), s / (rows * th)
  }
}'
