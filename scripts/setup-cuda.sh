#!/usr/bin/env bash
# The trainer against a CUDA libtorch (docs/building.md, "A CUDA build"), beside the
# default build:
# - makes a second virtual environment .venv-cuda with the pinned PyPI torch wheel of
#   python/requirements-cuda.txt (a CUDA 13.2 libtorch and its nvidia-* runtime wheels,
#   about 5.5 GB);
# - configures build-cuda/ with GALA_TORCH_DIR at that wheel's libtorch;
# - builds gala-train, gala-encode and the trainer's tests.
# The default build (build/, Debian's CPU libtorch) and .venv are untouched. A GPU is
# not needed to build; `ctest --test-dir build-cuda -R train_` runs the tests on the CPU.
#
#   scripts/setup-cuda.sh [--no-build] [--build-dir DIR]
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="$root/build-cuda"
do_build=1
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) do_build=0 ;;
    --build-dir) build_dir="$2"; shift ;;
    *) echo "setup-cuda.sh: error: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done

"$root/scripts/setup.sh" --no-build  # the Debian packages and .venv (MuJoCo, Arrow)

venv="$root/.venv-cuda"
requirements="$root/python/requirements-cuda.txt"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup-cuda: creating the virtual environment $venv"
  /usr/bin/python3 -m venv "$venv"
fi
want="$(grep -E '^torch==' "$requirements")"
have="$("$venv/bin/python" -m pip list --disable-pip-version-check --format=freeze 2>/dev/null | grep -E '^torch==' || true)"
if [ "${have%%+*}" != "$want" ]; then
  echo "setup-cuda: installing $want into $venv (about 5.5 GB with its CUDA runtime wheels)"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$requirements"
else
  echo "setup-cuda: $want present in $venv"
fi
torch_dir="$("$venv/bin/python" -c 'import os, torch; print(os.path.dirname(torch.__file__))')"

[ "$do_build" -eq 1 ] || exit 0
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" \
    -DGALA_TORCH_DIR="$torch_dir" -DGALA_BUILD_BENCHMARKS=OFF
else
  cmake -S "$root" -B "$build_dir" -DGALA_TORCH_DIR="$torch_dir"
fi
cmake --build "$build_dir" -j "${GALA_JOBS:-$(nproc)}" --target gala-train gala-encode train_test
echo "setup-cuda: built $build_dir/bin/gala-train against $torch_dir"
