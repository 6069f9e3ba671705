#!/usr/bin/env bash
# Peak memory (maximum resident set size, /usr/bin/time -f %M, KiB) of gala-convert
# (synthetic inputs), gala-check, gala-make-example and gala-train (examples/train_tiny.yaml,
# a few steps) at 1x and 10x dataset size (number of episodes) and at 10x episode length
# (frames per episode). The goal (issue 9): flat in the number of episodes, at most linear
# in the length of one episode. Results: docs/memory.md.
#
#   bench/memory.sh BIN_DIR [WORK_DIR]
#
# Knobs (environment): EPISODES (24), FRAMES (100), GROUP (8: --group-size of the first
# convert row; the second row uses the default, 64), TRAIN_STEPS (5), KEEP=1 keeps WORK_DIR.
set -euo pipefail
bin="${1:?usage: bench/memory.sh BIN_DIR [WORK_DIR]}"
bin="$(cd "$bin" && pwd)"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="${2:-$(mktemp -d "${TMPDIR:-/tmp}/gala-memory-XXXXXX")}"
mkdir -p "$work"
[ "${KEEP:-0}" = 1 ] || trap 'rm -rf "$work"' EXIT
E="${EPISODES:-24}"
F="${FRAMES:-100}"
G="${GROUP:-8}"
S="${TRAIN_STEPS:-5}"
TIME=/usr/bin/time
[ -x "$TIME" ] || { echo "memory.sh: needs GNU time at /usr/bin/time" >&2; exit 2; }

# Peak RSS of one command in KiB (GNU time's %M: anonymous and file-backed pages, so
# mapped shards count), then, after a space, the peak of its anonymous part (RssAnon of
# /proc/PID/status, sampled every 10 ms: a lower bound). Output of the command: last.log.
peak() {
  "$TIME" -f %M -o "$work/peak" "$@" >"$work/last.log" 2>&1 &
  local tpid=$! cpid="" anon=0 k v rest
  while kill -0 "$tpid" 2>/dev/null; do
    [ -n "$cpid" ] || read -r cpid rest <"/proc/$tpid/task/$tpid/children" 2>/dev/null || true
    if [ -n "$cpid" ] && [ -r "/proc/$cpid/status" ]; then
      while read -r k v rest; do
        if [ "$k" = RssAnon: ]; then ((v > anon)) && anon=$v; break; fi
      done <"/proc/$cpid/status" 2>/dev/null || true
    fi
    sleep 0.01
  done
  if ! wait "$tpid"; then
    echo "memory.sh: failed: $*" >&2
    tail -n 5 "$work/last.log" >&2
    exit 1
  fi
  echo "$(tail -n 1 "$work/peak") $anon"
}
# "total anon" in KiB -> "total (anon)" in MiB
mib() { awk -v t="${1% *}" -v a="${1#* }" 'BEGIN { printf "%.1f (%.1f)", t / 1024, a / 1024 }'; }
size_mb() { du -sm "$1" | cut -f1; }

# the three workloads: name, episodes, frames
names=(1x 10x-episodes 10x-length)
episodes=("$E" $((10 * E)) "$E")
frames=("$F" "$F" $((10 * F)))

declare -A R   # R[row,col] = KiB
declare -A D   # dataset sizes
for c in 0 1 2; do
  n="${episodes[$c]}" t="${frames[$c]}" w="$work/${names[$c]}"
  mkdir -p "$w/raw"
  for ((i = 0; i < n; i++)); do
    if ((i % 2 == 0)); then echo "gripper $t"; else echo "hand $t"; fi >"$w/raw/in-$(printf %05d "$i").txt"
  done
  R[convert_g,$c]=$(peak "$bin/gala-convert" synthetic "$w/raw/*.txt" -o "$w/out-g" --group-size "$G" -q)
  R[convert_d,$c]=$(peak "$bin/gala-convert" synthetic "$w/raw/*.txt" -o "$w/out-d" -q)
  R[check_g,$c]=$(peak "$bin/gala-check" -q "$w/out-g")
  R[check_d,$c]=$(peak "$bin/gala-check" -q "$w/out-d")
  D[convert,$c]="$(size_mb "$w/out-g") MB"
  rm -rf "$w/out-d"
  # example datasets for training: half grippers, half hands, with the camera stream
  R[make,$c]=$(peak "$bin/gala-make-example" "$w/example" --grippers $((n / 2)) --hands $((n / 2)) --frames "$t" --images)
  D[example,$c]="$(size_mb "$w/example") MB"
  if [ -x "$bin/gala-train" ]; then
    R[train,$c]=$(peak "$bin/gala-train" "$src/examples/train_tiny.yaml" --dataset "$w/example" \
      --output "$w/run" --steps "$S" -q)
  else
    R[train,$c]="0 0"
  fi
  rm -rf "$w/out-g" "$w/example" "$w/run"
done

printf '\n'
printf 'workloads: 1x = %d episodes x %d frames; 10x episodes = %d x %d; 10x length = %d x %d\n' \
  "$E" "$F" $((10 * E)) "$F" "$E" $((10 * F))
printf 'converted (--group-size %d): %s, %s, %s; example datasets (--images): %s, %s, %s\n' "$G" \
  "${D[convert,0]}" "${D[convert,1]}" "${D[convert,2]}" "${D[example,0]}" "${D[example,1]}" "${D[example,2]}"
printf '%s: %d cores\n\n' "$(uname -n)" "$(nproc)"
printf '| %-44s | %15s | %15s | %15s |\n' "peak RSS (anonymous part), MiB" "1x" "10x episodes" "10x length"
printf '|%s|%s|%s|%s|\n' "----------------------------------------------" "----------------:" "----------------:" \
  "----------------:"
row() {
  printf '| %-44s | %15s | %15s | %15s |\n' "$1" "$(mib "${R[$2,0]}")" "$(mib "${R[$2,1]}")" "$(mib "${R[$2,2]}")"
}
row "gala-convert synthetic --group-size $G" convert_g
row "gala-convert synthetic (default group 64)" convert_d
row "gala-check (the --group-size $G output)" check_g
row "gala-check (the group-64 output)" check_d
row "gala-make-example --images" make
if [ -x "$bin/gala-train" ]; then row "gala-train train_tiny.yaml, $S steps" train; fi
