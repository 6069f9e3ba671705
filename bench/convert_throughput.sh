#!/usr/bin/env bash
# Whole-process conversion throughput on one core, into the page cache: writes EPISODES
# DROID-layout episodes of STEPS frames (bench/io/droid_raw.cpp), then for each storage
# option times `gala-convert droid -j 1` pinned to one core (median of RUNS), the bare
# process (`gala-convert --help`), and a plain sequential write of the same bytes with dd,
# and prints frames/s/core after start-up and the write rate against dd's.
#
#   bench/convert_throughput.sh [BUILD_DIR] [EPISODES] [STEPS] [RUNS]
#
# Output goes to $GALA_BENCH_DIR (default: a folder in /dev/shm, i.e. the page cache).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
episodes="${2:-40}"
steps="${3:-300}"
runs="${4:-5}"
work="${GALA_BENCH_DIR:-/dev/shm/gala-convert-bench-$$}"
convert="$build/bin/gala-convert"
spec="$root/embodiments/robotiq_2f85"
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT
"$build/bench/gala_bench_droid_raw" "$work/raw" "$episodes" "$steps"
frames=$((episodes * steps))

# median wall, user and sys seconds of `runs` runs of "$@" on core 0
timed() {
  local i
  for ((i = 0; i < runs; ++i)); do
    rm -rf "$work/out"
    /usr/bin/time -f "%e %U %S" -o "$work/time" taskset -c 0 "$@" >/dev/null 2>&1
    cat "$work/time"
  done | sort -n | awk -v n="$runs" 'NR == int((n + 1) / 2)'
}

read -r bare _ _ <<<"$(timed "$convert" --help)"
echo "bare process (gala-convert --help): ${bare} s wall; $frames frames per run, one core"
printf '%-34s %8s %8s %8s %10s %12s %12s\n' options wall_s user_s sys_s MB frames/s/core MB/s
for opts in "" "--points-dtype f16" "--codec zstd" "--codec zstd --points-dtype f16"; do
  # shellcheck disable=SC2086
  read -r wall user sys <<<"$(timed "$convert" droid "$work/raw/*/" -o "$work/out" -e "$spec" -j 1 -q $opts)"
  rm -rf "$work/out"
  # shellcheck disable=SC2086
  taskset -c 0 "$convert" droid "$work/raw/*/" -o "$work/out" -e "$spec" -j 1 -q $opts >/dev/null 2>&1
  bytes=$(du -sb "$work/out" | cut -f1)
  awk -v o="${opts:-f32, no compression}" -v w="$wall" -v u="$user" -v s="$sys" -v b="$bytes" -v f="$frames" \
    -v bare="$bare" 'BEGIN { t = w - bare; if (t <= 0) t = 1e-9;
      printf "%-34s %8.3f %8.2f %8.2f %10.1f %12.0f %12.0f\n", o, w, u, s, b / 1e6, f / t, b / 1e6 / t }'
done
# the machine's plain sequential write of the f32 output's size, into the same folder
rm -rf "$work/out"
bytes_f32=$(
  taskset -c 0 "$convert" droid "$work/raw/*/" -o "$work/out" -e "$spec" -j 1 -q >/dev/null 2>&1
  du -sb "$work/out" | cut -f1
)
mib=$(( (bytes_f32 + 1048575) / 1048576 ))
read -r ddwall _ _ <<<"$(timed dd if=/dev/zero of="$work/dd" bs=4M count=$(( (mib + 3) / 4 )) status=none)"
rm -f "$work/dd"
awk -v m="$mib" -v w="$ddwall" 'BEGIN { printf "dd sequential write of %d MiB (4 MiB blocks, one core): %.3f s, %.0f MB/s\n", m, w, m * 1.048576 / w }'
