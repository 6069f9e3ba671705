#!/usr/bin/env bash
# Sets up and builds gala, then runs the main job on built-in example data:
# writes a small example dataset, checks it with gala-check and summarises it with gala-inspect.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${GALA_BUILD_DIR:-$root/build}"
out="${1:-$root/example-output}"
"$root/scripts/setup.sh" --build-dir "$build_dir"
"$root/examples/quickstart.sh" "$build_dir/bin" "$out"
