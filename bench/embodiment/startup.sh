#!/usr/bin/env bash
# Start-up figures of whole gala-convert processes, median of N runs (milliseconds):
#   bare  gala-convert --help
#   off   gala-convert droid, 1 episode x 10 frames, start-up cache off (GALA_CACHE_DIR=off)
#   cold  the same with an empty cache folder (the job computes and writes the entry)
#   warm  the same with the entry a previous job wrote
# Usage: bench/embodiment/startup.sh [BUILD_DIR] [EMBODIMENT_DIR|heavy] [N]
# (defaults: build, embodiments/robotiq_2f85, 15; `heavy`: robotiq_2f85 with a
# 327,680-triangle base mesh). The episode and the heavy spec are written by
# build/bench/startup_bench --write-droid / --write-heavy.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$root/build}
spec=${2:-$root/embodiments/robotiq_2f85}
n=${3:-15}
convert=$build/bin/gala-convert
work=$(mktemp -d "${TMPDIR:-/tmp}/gala_startup_XXXXXX")
trap 'rm -rf "$work"' EXIT
"$build/bench/startup_bench" --write-droid "$work/droid/ep"
if [[ $spec == heavy ]]; then
  spec=$work/robotiq_heavy
  "$build/bench/startup_bench" --write-heavy "$spec"
fi

# milliseconds of one run of "$@" (output discarded)
ms() {
  local t0 t1
  t0=$(date +%s%N)
  "$@" > /dev/null 2>&1
  t1=$(date +%s%N)
  echo $(((t1 - t0) / 1000000))
}
median() { sort -n | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
job() { # job CACHE_DIR: one droid conversion into a fresh output folder
  rm -rf "$work/out"
  GALA_CACHE_DIR=$1 "$convert" droid -q -j 1 -e "$spec" -o "$work/out" "$work/droid/ep"
}

bare=() off=() cold=() warm=()
mkdir -p "$work/warm"
job "$work/warm" > /dev/null 2>&1  # the entry the warm runs find
for i in $(seq "$n"); do
  bare+=("$(ms env GALA_CACHE_DIR=off "$convert" --help)")
  off+=("$(ms job off)")
  rm -rf "$work/cold"
  cold+=("$(ms job "$work/cold")")
  warm+=("$(ms job "$work/warm")")
done
b=$(printf '%s\n' "${bare[@]}" | median)
o=$(printf '%s\n' "${off[@]}" | median)
c=$(printf '%s\n' "${cold[@]}" | median)
w=$(printf '%s\n' "${warm[@]}" | median)
echo "spec: $spec ($n runs each, median ms)"
echo "bare (--help)      $b"
echo "droid, cache off   $o   (+$(echo "$o - $b" | bc) over bare)"
echo "droid, cold cache  $c   (+$(echo "$c - $b" | bc))"
echo "droid, warm cache  $w   (+$(echo "$w - $b" | bc))"
