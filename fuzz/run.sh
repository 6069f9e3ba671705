#!/usr/bin/env bash
# Runs every libFuzzer target of a GALA_BUILD_FUZZERS build for a time each and prints,
# per harness, the executions, the coverage reached and whether it found anything.
#
#   fuzz/run.sh BUILD_DIR SECONDS_PER_HARNESS [HARNESS ...]
#
# Corpora live in BUILD_DIR/fuzz-corpus/<harness> (seeded by the harness itself on the
# first run) and grow from run to run; findings are written to BUILD_DIR/fuzz-findings/.
set -euo pipefail
build="${1:?usage: fuzz/run.sh BUILD_DIR SECONDS [HARNESS ...]}"
seconds="${2:?usage: fuzz/run.sh BUILD_DIR SECONDS [HARNESS ...]}"
shift 2
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(shard manifest pair_file embodiment joint_log human droid train_config)
mkdir -p "$build/fuzz-findings"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# what is not gala's: see docs/building.md#sanitizers-and-fuzzing
export ASAN_OPTIONS="allocator_may_return_null=1:${ASAN_OPTIONS:-}"
export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp"
printf '%-13s %10s %8s %8s  %s\n' harness execs cov ft result
for h in "${harnesses[@]}"; do
  bin="$build/fuzz/fuzz_$h"
  corpus="$build/fuzz-corpus/$h"
  [ -x "$bin" ] || { echo "fuzz/run.sh: error: $bin not built (configure with -DGALA_BUILD_FUZZERS=ON)" >&2; exit 2; }
  if [ ! -d "$corpus" ]; then mkdir -p "$corpus"; "$bin" "-gala_seeds=$corpus" >/dev/null 2>&1; fi
  log="$build/fuzz-findings/$h.log"
  set +e
  "$bin" "$corpus" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -max_len=262144 \
    -artifact_prefix="$build/fuzz-findings/$h-" -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  if [ $rc -eq 0 ]; then result="no finding"; else result="FINDING (see $log)"; fi
  printf '%-13s %10s %8s %8s  %s\n' "$h" "$execs" "$cov" "$ft" "$result"
done
