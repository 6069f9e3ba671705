#!/usr/bin/env bash
# Data-parallel training throughput on this machine, for each configuration given:
# gala-train in 1 process; two independent 1-process runs at once, each on its half of the
# CPUs (what the machine gives two processes that never wait for each other: the ceiling
# of any 2-process job here); and 2 data-parallel processes (rendezvous file, each rank one
# torch thread, --bind-cores) with the same global batch (strong scaling: each rank takes
# half of every step) and with twice the global batch (weak scaling: each rank takes a
# whole one-process batch). Prints steps/s, pairs/s (the job's and per process), rank 0's
# data-wait and collective shares, from the steady part of log.jsonl (the first WARMUP
# steps left out), and the speed-up over 1 process. GALA_BENCH_BIND=0 leaves the ranks
# unbound.
#
#   bench/train_scaling.sh [BUILD_DIR] [STEPS] [CONFIG.yaml ...]
#
# Default configurations: examples/train_tiny.yaml and every key at its default. Data: gala-make-example --grippers 4 --hands 4 --frames 120.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
steps="${2:-60}"
shift 2 || true
configs=("$@")
[ ${#configs[@]} -gt 0 ] || configs=("$root/examples/train_tiny.yaml" default)
warmup=10
train="$build/bin/gala-train"
work="${GALA_BENCH_DIR:-/dev/shm/gala-train-scaling-$$}"
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT
"$build/bin/gala-make-example" "$work/ds" --grippers 4 --hands 4 --frames 120 --images >/dev/null
printf 'cores: %s (%s)\n' "$(nproc)" "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"

# "steps_per_s pairs_per_s data_wait_share comm_share" of a run folder's log.jsonl after the warm-up
figures() {
  /usr/bin/python3 - "$1/log.jsonl" "$warmup" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])][int(sys.argv[2]):]
t = sum(l["step_s"] for l in lines)
pairs = sum(l["pairs_per_s"] * l["step_s"] for l in lines)
wait = sum(l["data_wait_share"] * l["step_s"] for l in lines)
comm = sum(l.get("comm_share", 0) * l["step_s"] for l in lines)
print("%.2f %.1f %.3f %.3f" % (len(lines) / t, pairs / t, wait / t, comm / t))
PY
}

bind=(--bind-cores)
[ "${GALA_BENCH_BIND:-1}" != 0 ] || bind=()
cpus=$(nproc)
half=$((cpus / 2 > 0 ? cpus / 2 : 1))
for cfg in "${configs[@]}"; do
  if [ "$cfg" = default ]; then
    # every key at its default (gala-train.md): the reference model's sizes
    cfg="$work/default.yaml"
    printf 'data:\n  dataset: %s\ntrain:\n  log_every: 1000\n' "$work/ds" >"$cfg"
  fi
  # the file's train.batch_size (a "batch_size: N" line), else the default 32
  batch=$(grep -oE '^\s+batch_size:\s*[0-9]+' "$cfg" | grep -oE '[0-9]+$' || echo 32)
  echo "== $(basename "$cfg") (global batch $batch; $steps steps, the first $warmup left out; ranks ${bind[*]:-unbound})"
  printf '%-38s %9s %10s %12s %10s %8s\n' run steps/s pairs/s pairs/s/proc data_wait comm
  base=""
  row() {  # name processes out
    local sps pps wait comm
    read -r sps pps wait comm <<<"$(figures "$3")"
    [ -z "${4:-}" ] || pps=$(echo "$pps + $4" | bc -l)
    printf '%-38s %9s %10.1f %12.1f %9.1f%% %7.1f%%' "$1" "$sps" "$pps" "$(echo "$pps / $2" | bc -l)" \
      "$(echo "$wait * 100" | bc -l)" "$(echo "$comm * 100" | bc -l)"
    if [ -n "$base" ]; then printf '   %.2fx pairs/s of 1 process' "$(echo "$pps / $base" | bc -l)"; else base=$pps; fi
    printf '\n'
  }
  one() {  # out [taskset cpus]
    local pre=()
    [ -z "${2:-}" ] || pre=(taskset -c "$2")
    "${pre[@]}" "$train" "$cfg" --dataset "$work/ds" --output "$1" --steps "$steps" --threads 1 -q --set "train.batch_size=$batch"
  }
  ranks() {  # out global_batch
    rm -rf "$work/store"
    for ((r = 0; r < 2; ++r)); do
      WORLD_SIZE=2 RANK=$r "$train" "$cfg" --dataset "$work/ds" --output "$1" --steps "$steps" --threads 1 -q \
        --set "train.batch_size=$2" --dist-file "$work/store" "${bind[@]}" &
    done
    wait
  }
  rm -rf "$work"/run-*
  one "$work/run-1"
  row "1 process, batch $batch" 1 "$work/run-1"
  one "$work/run-i0" "0-$((half - 1))" &
  one "$work/run-i1" "$half-$((2 * half - 1))" &
  wait
  read -r _ pps1 _ _ <<<"$(figures "$work/run-i1")"
  row "2 independent runs, batch $batch each" 2 "$work/run-i0" "$pps1"
  ranks "$work/run-s" "$batch"
  row "2 processes, batch $batch (strong)" 2 "$work/run-s"
  ranks "$work/run-w" "$((2 * batch))"
  row "2 processes, batch $((2 * batch)) (weak)" 2 "$work/run-w"
done
