#!/usr/bin/env bash
# LeRobot conversion throughput on one core, into the page cache: writes a GR-1-style
# dataset (bench/io/lerobot_raw_main.cpp: EPISODES episodes of STEPS frames, the 44-value
# GR-1 state sliced by meta/modality.json, one 256×256 ego-view MP4), then times
# `gala-convert lerobot -j 1` pinned to core 0 with the shipped Fourier hands (both
# sides), without and with --images (median of RUNS), and prints frames/s after the bare
# process start-up (`gala-convert --help`).
#
#   bench/lerobot_throughput.sh [BUILD_DIR] [EPISODES] [STEPS] [RUNS] [VERSION]
#
# Output goes to $GALA_BENCH_DIR (default: a folder in /dev/shm, i.e. the page cache).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
episodes="${2:-20}"
steps="${3:-200}"
runs="${4:-3}"
version="${5:-v3.0}"
work="${GALA_BENCH_DIR:-/dev/shm/gala-lerobot-bench-$$}"
convert="$build/bin/gala-convert"
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT
"$build/bench/gala_bench_lerobot_raw" "$work/gr1_bench" "$episodes" "$steps" "$version"
frames=$((episodes * steps))

# median wall seconds of `runs` runs of "$@" on core 0
timed() {
  local i
  for ((i = 0; i < runs; ++i)); do
    rm -rf "$work/out"
    /usr/bin/time -f "%e" -o "$work/time" taskset -c 0 "$@" >/dev/null 2>&1
    cat "$work/time"
  done | sort -n | awk -v n="$runs" 'NR == int((n + 1) / 2)'
}

bare="$(timed "$convert" --help)"
echo "LeRobot $version, $episodes episodes x $steps frames ($frames frames), two Fourier hands, one core"
echo "bare process (gala-convert --help): ${bare} s"
printf '%-32s %8s %14s\n' options wall_s frames/s
for opts in "" "--images" "--images --image-width 0"; do
  # shellcheck disable=SC2086
  wall="$(timed "$convert" lerobot "$work/gr1_bench" -o "$work/out" -j 1 -q \
    -e "$root/embodiments/fourier_hand_left" -e "$root/embodiments/fourier_hand_right" $opts)"
  awk -v o="${opts:-no video}" -v w="$wall" -v f="$frames" -v bare="$bare" \
    'BEGIN { t = w - bare; if (t <= 0) t = 1e-9; printf "%-32s %8.3f %14.0f\n", o, w, f / t }'
done
