#!/usr/bin/env bash
# Median wall time of one command run by several calib binaries in turn:
# run 1 of every binary, then run 2 of every binary, and so on, so that a
# drift of the machine's speed (docs/choices.md: 10-15 % within the hour on
# the development VM) falls on all of them alike. Prints, per binary, the
# median and the minimum in ms, the ratio of medians to the first binary,
# and the median CPU time (user + system, the command and its children) over
# the median wall time: the cores it used. On the development VM a slow
# phase is often a core lost to the host (no steal time is reported there):
# the wall time grows and the cores used fall, while the CPU time does not.
# Usage: benchmarks/alternate.sh RUNS BINARY... -- ARGS...
#   e.g. benchmarks/alternate.sh 21 /tmp/calib_old build/bin/calib -- fit --data f.h5 ...
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: $0 RUNS BINARY... -- ARGS..." >&2; exit 2; }
runs=$1; shift
binaries=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do binaries+=("$1"); shift; done
[ "${1:-}" = "--" ] || { echo "$0: put -- between the binaries and the command's arguments" >&2; exit 2; }
shift
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for _ in $(seq "$runs"); do
  for i in "${!binaries[@]}"; do
    start=$(date +%s%N)
    /usr/bin/time -f '%U %S' -o "$work/cpu" "${binaries[$i]}" "$@" >/dev/null 2>&1 ||
      { echo "$0: ${binaries[$i]} failed" >&2; exit 1; }
    end=$(date +%s%N)
    echo $(( (end - start) / 1000 )) >> "$work/$i"
    awk '{ print ($1 + $2) * 1000 }' "$work/cpu" >> "$work/cpu-$i"
  done
done
first=""
for i in "${!binaries[@]}"; do
  cpu=$(sort -n "$work/cpu-$i" | awk '{ c[NR] = $1 } END { print (NR % 2) ? c[(NR + 1) / 2] : (c[NR / 2] + c[NR / 2 + 1]) / 2 }')
  sort -n "$work/$i" | awk -v name="${binaries[$i]}" -v first="$first" -v cpu="$cpu" '
    { t[NR] = $1 / 1000 }
    END {
      m = (NR % 2) ? t[(NR + 1) / 2] : (t[NR / 2] + t[NR / 2 + 1]) / 2
      printf "%-40s median %9.1f ms  min %9.1f ms  (%d runs)", name, m, t[1], NR
      if (first != "") printf "  %.3f of the first", m / first
      printf "  CPU %.0f ms, %.2f cores", cpu, cpu / m
      printf "\n"
      print m > "/dev/stderr"
    }' 2> "$work/median-$i"
  [ -n "$first" ] || first=$(cat "$work/median-$i")
done
