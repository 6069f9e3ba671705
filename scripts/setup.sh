#!/usr/bin/env bash
# Installs the Debian packages gala needs and the project's Python virtual environment
# .venv with the pinned packages of python/requirements.txt (MuJoCo 3, whose wheel the
# C++ build links) and HDF5 1.14.5 in .deps/ (scripts/build-hdf5.sh), idempotent and
# quick when all are present, then configures and
# builds the project (Release, ccache when available) and installs the Python package
# `gala` (python/, bindings over the library) into .venv.
#
#   scripts/setup.sh [--no-build] [--build-dir DIR] [-- extra cmake args]
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${GALA_BUILD_DIR:-$root/build}"
do_build=1
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) do_build=0 ;;
    --build-dir) build_dir="$2"; shift ;;
    --) shift; extra=("$@"); break ;;
    *) echo "setup.sh: error: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done

# one list, shared with docs/building.md
packages=(
  build-essential cmake ninja-build ccache pkg-config git curl ca-certificates
  liburdfdom-dev libassimp-dev libeigen3-dev libpcl-dev libopencv-dev libcgal-dev
  libembree-dev libtorch-dev libgloo-dev libhdf5-dev
  nlohmann-json3-dev libvalijson-dev libcli11-dev libzstd-dev libtbb-dev
  libgtest-dev libgmock-dev libbenchmark-dev libyaml-cpp-dev libspdlog-dev libfmt-dev
  libxxhash-dev libnanoflann-dev libopenblas0-pthread
  python3-numpy python3-h5py python3-venv python3-pytest python3-torch python3-matplotlib
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "setup: all ${#packages[@]} Debian packages present"
fi

# the project's virtual environment: Debian's python3 with its numpy/h5py visible, plus
# the pinned packages of python/requirements.txt (one `name==version` a line); pip runs
# only when one of them is not installed at that version
venv="$root/.venv"
requirements="$root/python/requirements.txt"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating the Python virtual environment $venv"
  /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
pinned=() absent=()
while read -r line; do
  line="${line%%#*}"; line="${line//[[:space:]]/}"
  [ -n "$line" ] || continue
  [[ "$line" =~ ^([A-Za-z0-9_.-]+)==([A-Za-z0-9_.+-]+)$ ]] ||
    { echo "setup.sh: error: python/requirements.txt: '$line' is not pinned as name==version" >&2; exit 2; }
  pinned+=("$line")
  dist="$(tr '.-' '__' <<< "${BASH_REMATCH[1]}")-${BASH_REMATCH[2]}.dist-info"
  find "$venv"/lib/python3*/site-packages -maxdepth 1 -iname "$dist" 2>/dev/null | grep -q . || absent+=("$line")
done < "$requirements"
if [ ${#absent[@]} -gt 0 ]; then
  echo "setup: installing ${#absent[@]} Python packages into .venv: ${absent[*]}"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q "${pinned[@]}"
else
  echo "setup: all ${#pinned[@]} pinned Python packages present in .venv"
fi

# HDF5 1.14.5 in .deps/, which the build prefers to Debian 12's 1.10.8 (that one crashes or
# hangs on some damaged downloads; docs/building.md#hdf5); GALA_HDF5=system skips it
if [ "${GALA_HDF5:-}" != system ]; then
  "$root/scripts/build-hdf5.sh" "$root/.deps/hdf5-1.14.5"
fi

[ "$do_build" -eq 1 ] || exit 0

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build_dir" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "${extra[@]}"
elif [ ${#extra[@]} -gt 0 ]; then
  cmake -S "$root" -B "$build_dir" "${extra[@]}"
fi
jobs="${GALA_JOBS:-$(nproc)}"
cmake --build "$build_dir" -j "$jobs"

# the Python package, built against this checkout in build-python/ (incremental); CC/CXX
# are those CMake picks for the C++ build, so ccache serves both builds the same objects
echo "setup: installing the Python package gala (python/) into .venv"
CC="${CC:-cc}" CXX="${CXX:-c++}" CMAKE_BUILD_PARALLEL_LEVEL="$jobs" \
  "$venv/bin/python" -m pip install --disable-pip-version-check -q --no-build-isolation --no-deps "$root/python"
