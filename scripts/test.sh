#!/usr/bin/env bash
# Sets up and builds gala (scripts/setup.sh), then runs the whole test suite: the C++
# tests with ctest, then the Python package's tests with pytest (python/tests).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${GALA_BUILD_DIR:-$root/build}"
"$root/scripts/setup.sh" --build-dir "$build_dir"
ctest --test-dir "$build_dir" --output-on-failure -j "${GALA_JOBS:-$(nproc)}" "$@"
echo "test: Python package (pytest python/tests)"
GALA_BIN="$build_dir/bin" "$root/.venv/bin/python" -m pytest -q -p no:cacheprovider "$root/python/tests"
