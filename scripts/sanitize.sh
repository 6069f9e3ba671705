#!/usr/bin/env bash
# Builds gala with AddressSanitizer and UndefinedBehaviorSanitizer (clang, with the
# libFuzzer targets) in build-asan/ and runs the test suite there. With
# GALA_SANITIZE_TRAINER=1 it then builds the trainer's tests with GCC and the same
# sanitizers in build-asan-gcc/ and runs them (libtorch's headers do not compile with
# clang 14; cold, that stage compiles libtorch-heavy files under ASan for longer than
# CI's limit leaves on 2 cores, so CI leaves it out). See docs/building.md. Installs clang if missing.
#
#   scripts/sanitize.sh [extra ctest args for the clang stage]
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
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DGALA_SANITIZE=address,undefined -DGALA_BUILD_FUZZERS=ON -DGALA_BUILD_BENCHMARKS=OFF "${launcher[@]}"
fi
cmake --build "$build_dir" -j "${GALA_JOBS:-$(nproc)}"
# HDF5 asks for absurd allocations on some damaged files and handles the failure;
# tests/lsan.supp names third-party leaks only. install_export and install_shard_only
# cannot link sanitized libraries into their plain downstream projects; the kill -9
# trials are about timing.
ASAN_OPTIONS="allocator_may_return_null=1:${ASAN_OPTIONS:-}" LSAN_OPTIONS="suppressions=$root/tests/lsan.supp" \
  ctest --test-dir "$build_dir" --output-on-failure -j "${GALA_JOBS:-$(nproc)}" -LE crash -E 'install_(export|shard_only)' "$@"

# the trainer (gala-train, gala-encode and their library) under the same sanitizers, GCC
[ "${GALA_SANITIZE_TRAINER:-0}" != 0 ] || exit 0
gcc_dir="${GALA_ASAN_GCC_BUILD_DIR:-$root/build-asan-gcc}"
if [ ! -f "$gcc_dir/CMakeCache.txt" ]; then
  CC=gcc CXX=g++ cmake -S "$root" -B "$gcc_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DGALA_SANITIZE=address,undefined -DGALA_BUILD_FUZZERS=OFF -DGALA_BUILD_BENCHMARKS=OFF "${launcher[@]}"
fi
cmake --build "$gcc_dir" -j "${GALA_JOBS:-$(nproc)}" --target train_test
GALA_CACHE_DIR=off ASAN_OPTIONS="allocator_may_return_null=1:${ASAN_OPTIONS:-}" \
  LSAN_OPTIONS="suppressions=$root/tests/lsan.supp" "$gcc_dir/tests/train_test"
