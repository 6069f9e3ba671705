#!/usr/bin/env bash
# Builds HDF5 1.14.5 (the C and C++ libraries only) from Debian 13's source package into
# PREFIX as static libraries. scripts/setup.sh runs it, and the build then uses them in place
# of Debian 12's 1.10.8, which crashes or hangs on some damaged files (docs/building.md#hdf5
# says why, and how to choose another HDF5):
#
#   scripts/build-hdf5.sh [PREFIX]          (default: .deps/hdf5-1.14.5 in the checkout)
#   cmake ... -DGALA_HDF5_DIR=PREFIX        (for a PREFIX elsewhere)
#
# The source is Debian's (deb.debian.org, checked against the SHA-256 that trixie's Sources
# index gives), so it is reachable wherever the Debian archive is. gala's patches in
# scripts/hdf5-patches/ (each says what it fixes) are applied to it, and their SHA-256 is
# recorded in PREFIX/share/gala-hdf5-patches.sha256. Takes about 2.5 minutes on 2 cores; a
# PREFIX that already holds this version with these patches is left as it is.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
prefix="${1:-$root/.deps/hdf5-1.14.5}"
version=1.14.5
tarball="hdf5_${version}+repack.orig.tar.gz"
url="http://deb.debian.org/debian/pool/main/h/hdf5/$tarball"
sha256=71cdb04c151ef4e8a7f88907adfc4f3b75afd44e96fbd55775e1c9d7c4e7c112

patches=("$root"/scripts/hdf5-patches/*.patch)
# the mark covers the patches and this script (its build options)
patches_sha="$(cat "${patches[@]}" "${BASH_SOURCE[0]}" | sha256sum | cut -d' ' -f1)"
marker="$prefix/share/gala-hdf5-patches.sha256"
if [ -f "$prefix/include/H5public.h" ] && grep -q "H5_VERS_INFO *\"HDF5 library version: $version\"" "$prefix/include/H5public.h" &&
   [ "$(cat "$marker" 2>/dev/null)" = "$patches_sha" ]; then
  echo "build-hdf5.sh: HDF5 $version (gala patches: ${#patches[@]}) is already in $prefix"
  exit 0
fi
for tool in curl cmake ninja patch; do
  command -v "$tool" >/dev/null || { echo "build-hdf5.sh: error: '$tool' is missing (scripts/setup.sh --no-build installs it)" >&2; exit 1; }
done
work="$(mktemp -d "${TMPDIR:-/tmp}/gala-hdf5.XXXXXX")"
trap 'rm -rf "$work"' EXIT
echo "build-hdf5.sh: downloading $url"
curl -fsSL --retry 3 -o "$work/$tarball" "$url"
echo "$sha256  $work/$tarball" | sha256sum -c --quiet - ||
  { echo "build-hdf5.sh: error: $tarball does not have the expected SHA-256" >&2; exit 1; }
tar -xzf "$work/$tarball" -C "$work"
for p in "${patches[@]}"; do
  patch -d "$work/hdf5-${version}+repack" -p1 --quiet < "$p" ||
    { echo "build-hdf5.sh: error: $(basename "$p") does not apply" >&2; exit 1; }
done
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# static (position-independent) libraries, which gala links without exporting their
# symbols: Debian's 1.10.8 is loaded beside it (through VTK and GDAL, and by h5py in a
# Python process) and must keep binding to its own functions; zlib for DROID's and
# EgoDex's gzip-compressed datasets; no tools, tests, examples, Fortran, Java or the
# high-level library (gala uses none)
cmake -S "$work/hdf5-${version}+repack" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX="$prefix" -DBUILD_SHARED_LIBS=OFF -DBUILD_STATIC_LIBS=ON -DCMAKE_POSITION_INDEPENDENT_CODE=ON \
  -DHDF5_BUILD_CPP_LIB=ON -DHDF5_ENABLE_Z_LIB_SUPPORT=ON -DHDF5_ENABLE_SZIP_SUPPORT=OFF \
  -DHDF5_BUILD_TOOLS=OFF -DHDF5_BUILD_HL_LIB=OFF -DHDF5_BUILD_EXAMPLES=OFF -DBUILD_TESTING=OFF \
  -DHDF5_BUILD_FORTRAN=OFF -DHDF5_BUILD_JAVA=OFF "${launcher[@]}" >"$work/configure.log" 2>&1 ||
  { tail -30 "$work/configure.log" >&2; exit 1; }
ninja -C "$work/build" -j "${GALA_JOBS:-$(nproc)}" install >"$work/build.log" 2>&1 ||
  { tail -30 "$work/build.log" >&2; exit 1; }
echo "$patches_sha" > "$marker"
echo "build-hdf5.sh: HDF5 $version (gala patches: ${#patches[@]}) installed in $prefix"
echo "  the build uses it when it is .deps/hdf5-1.14.5 in the checkout; else configure gala with -DGALA_HDF5_DIR=$prefix"
