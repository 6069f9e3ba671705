#!/usr/bin/env bash
# Sets up and builds gala (scripts/setup.sh), then runs the whole test suite with ctest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${GALA_BUILD_DIR:-$root/build}"
"$root/scripts/setup.sh" --build-dir "$build_dir"
ctest --test-dir "$build_dir" --output-on-failure -j "${GALA_JOBS:-$(nproc)}" "$@"
