#!/usr/bin/env bash
# Builds gala with AddressSanitizer and UndefinedBehaviorSanitizer (clang, with the
# libFuzzer targets) in build-asan/ and runs the test suite there (docs/building.md).
# The Debian packages of scripts/setup.sh must be installed (it installs clang if missing).
#
#   scripts/sanitize.sh [extra ctest args]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${GALA_ASAN_BUILD_DIR:-$root/build-asan}"
"$root/scripts/setup.sh" --no-build
missing=()
for p in clang libclang-rt-14-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DGALA_SANITIZE=address,undefined -DGALA_BUILD_FUZZERS=ON -DGALA_BUILD_BENCHMARKS=OFF
fi
cmake --build "$build_dir" -j "${GALA_JOBS:-$(nproc)}"
# HDF5 1.10 asks for absurd allocations on some damaged files and handles the failure;
# tests/lsan.supp names third-party leaks only. install_export and install_shard_only
# cannot link sanitized libraries into their plain downstream projects; the kill -9
# trials are about timing.
ASAN_OPTIONS="allocator_may_return_null=1:${ASAN_OPTIONS:-}" LSAN_OPTIONS="suppressions=$root/tests/lsan.supp" \
  ctest --test-dir "$build_dir" --output-on-failure -j "${GALA_JOBS:-$(nproc)}" -LE crash -E 'install_(export|shard_only)' "$@"
