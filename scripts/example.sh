#!/usr/bin/env bash
# Sets up and builds gala, then runs the main job on built-in example data:
# writes a small example dataset, checks it with gala-check and summarises it with gala-inspect,
# trains, encodes and probes on it, then runs the paper's study on the small synthetic benchmark.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${GALA_BUILD_DIR:-$root/build}"
out="${1:-$root/example-output}"
"$root/scripts/setup.sh" --build-dir "$build_dir"
"$root/examples/quickstart.sh" "$build_dir/bin" "$out"
# then the paper's study on the small synthetic benchmark (docs/study.md; minutes on 2 cores)
if [ -x "$build_dir/bin/gala-train" ] && [ -z "${GALA_SKIP_STUDY:-}" ]; then
  echo "== 10. the paper's study, preset small (scripts/study.py; GALA_SKIP_STUDY=1 skips it)"
  /usr/bin/python3 "$root/scripts/study.py" --preset small --bin "$build_dir/bin" --out "$out/study"
  echo "study report: $out/study/report/report.md"
fi
