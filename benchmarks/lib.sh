# Shared by the whole-job scripts of benchmarks/ (sourced, not run).

# Median wall time (s) of running "$@" $runs times (runs: set by the caller).
median() {
  local times=()
  for _ in $(seq "${runs:?set runs first}"); do
    local t0 t1
    t0=$(date +%s.%N)
    "$@" >/dev/null
    t1=$(date +%s.%N)
    times+=("$(echo "$t1 - $t0" | bc -l)")
  done
  printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'
}

# $work: the folder given (created), or a fresh temporary one removed at exit.
work_dir() {
  work=${1:-}
  if [ -z "$work" ]; then
    work=$(mktemp -d)
    trap 'rm -rf "$work"' EXIT
  fi
  mkdir -p "$work"
}
