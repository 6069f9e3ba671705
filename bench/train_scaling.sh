#!/usr/bin/env bash
# Data-parallel training throughput on this machine: gala-train in 1 process and in 2
# processes (rendezvous file, each rank one torch thread), with the same global batch
# (strong scaling: each rank takes half of every step) and with twice the global batch
# (weak scaling: each rank takes a whole one-process batch), for each configuration given.
# Prints steps/s, pairs/s (the job's and per process) and rank 0's data-wait share, from
# the steady part of log.jsonl (the first WARMUP steps left out), and the speed-up.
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

# "steps_per_s pairs_per_s data_wait_share" of a run folder's log.jsonl after the warm-up
figures() {
  /usr/bin/python3 - "$1/log.jsonl" "$warmup" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])][int(sys.argv[2]):]
t = sum(l["step_s"] for l in lines)
pairs = sum(l["pairs_per_s"] * l["step_s"] for l in lines)
wait = sum(l["data_wait_share"] * l["step_s"] for l in lines)
print("%.2f %.1f %.3f" % (len(lines) / t, pairs / t, wait / t))
PY
}

for cfg in "${configs[@]}"; do
  if [ "$cfg" = default ]; then
    # every key at its default (gala-train.md): the reference model's sizes
    cfg="$work/default.yaml"
    printf 'data:\n  dataset: %s\ntrain:\n  log_every: 1000\n' "$work/ds" >"$cfg"
  fi
  # the file's train.batch_size (a "batch_size: N" line), else the default 32
  batch=$(grep -oE '^\s+batch_size:\s*[0-9]+' "$cfg" | grep -oE '[0-9]+$' || echo 32)
  echo "== $(basename "$cfg") (global batch $batch; $steps steps, the first $warmup left out)"
  printf '%-34s %9s %10s %12s %10s\n' run steps/s pairs/s pairs/s/proc data_wait
  base=""
  run_one() {  # name processes batch
    local name=$1 procs=$2 b=$3 out="$work/run-$1"
    rm -rf "$out" "$work/store"
    if [ "$procs" = 1 ]; then
      "$train" "$cfg" --dataset "$work/ds" --output "$out" --steps "$steps" --threads 1 -q --set "train.batch_size=$b"
    else
      for ((r = 0; r < procs; ++r)); do
        WORLD_SIZE=$procs RANK=$r "$train" "$cfg" --dataset "$work/ds" --output "$out" --steps "$steps" --threads 1 -q \
          --set "train.batch_size=$b" --dist-file "$work/store" &
      done
      wait
    fi
    read -r sps pps wait <<<"$(figures "$out")"
    printf '%-34s %9s %10s %12.1f %9.1f%%' "$name" "$sps" "$pps" "$(echo "$pps / $procs" | bc -l)" \
      "$(echo "$wait * 100" | bc -l)"
    if [ -n "$base" ]; then printf '   %.2fx pairs/s of 1 process' "$(echo "$pps / $base" | bc -l)"; else base=$pps; fi
    printf '\n'
  }
  run_one "1 process, batch $batch" 1 "$batch"
  run_one "2 processes, batch $batch (strong)" 2 "$batch"
  run_one "2 processes, batch $((2 * batch)) (weak)" 2 "$((2 * batch))"
done
