#!/usr/bin/env bash
# The install tests (tests/install/CMakeLists.txt): gala installed into a prefix and used
# by downstream projects through find_package(gala), as users do.
#
#   install_test.sh tree BUILD WORK                  install BUILD into WORK/prefix, check its headers
#   install_test.sh export WORK SRC LAUNCHER COMPONENT...
#                                                    downstream/: one program per component, run
#   install_test.sh shard-only WORK SRC LAUNCHER     shard_only/: gala::shard with heavy packages hidden
set -euo pipefail
mode="$1"; shift
fail() { echo "install_test: error: $*" >&2; exit 1; }

# configure + build a downstream project against WORK/prefix (quiet unless it fails)
build_downstream() {  # SRC BUILD_DIR LAUNCHER CMAKE_ARGS...
  local src="$1" dir="$2" launcher="$3"; shift 3
  local args=(-S "$src" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix"
              -DGALA_INCLUDE_DIR="$prefix/include" "$@")
  [ -n "$launcher" ] && args+=(-DCMAKE_CXX_COMPILER_LAUNCHER="$launcher")
  cmake "${args[@]}" > "$dir.configure.log" 2>&1 || { cat "$dir.configure.log" >&2; fail "configure of $src failed"; }
  cmake --build "$dir" --parallel 2 > "$dir.build.log" 2>&1 || { cat "$dir.build.log" >&2; fail "build of $src failed"; }
}

case "$mode" in
tree)
  build="$1"; work="$2"; prefix="$work/prefix"
  rm -rf "$work"; mkdir -p "$work"
  cmake --install "$build" --prefix "$prefix" > "$work/install.log"
  inc="$prefix/include/gala"
  # internal headers (torch, HDF5, the loaders' write access) are not installed
  for h in train/model_impl.h train/ops.h human/hdf5_limits.h embodiment/model_builder.h; do
    [ ! -e "$inc/$h" ] || fail "internal header installed: include/gala/$h"
  done
  # an installed header includes only standard and system headers, fmt, nlohmann_json,
  # Eigen (the public packages) and installed gala headers
  bad=0
  while IFS=: read -r file line; do
    target="$(sed -E 's/^#include [<"]([^>"]+)[>"].*/\1/' <<< "$line")"
    case "$line" in
      *'"'*) [ -e "$inc/$target" ] || { echo "${file#$prefix/}: includes \"$target\", which is not installed"; bad=1; } ;;
      *) grep -qE '^([a-z_0-9]+|(sys|fmt|nlohmann|Eigen)/.*|(unistd|pthread|signal|fcntl)\.h)$' <<< "$target" ||
           { echo "${file#$prefix/}: includes <$target>, not a public dependency"; bad=1; } ;;
    esac
  done < <(grep -rHE '^#include ' "$inc")
  [ "$bad" -eq 0 ] || fail "installed headers include more than the public dependencies"
  # the installed tools start as they are, without LD_LIBRARY_PATH (MuJoCo's library lies
  # outside the system folders: the install rpath names it)
  for tool in "$prefix"/bin/gala-*; do
    env -u LD_LIBRARY_PATH "$tool" --help > /dev/null 2> "$work/tool.log" ||
      { cat "$work/tool.log" >&2; fail "installed ${tool#$prefix/} does not start"; }
  done
  echo "install_tree: $(find "$inc" -name '*.h' | wc -l) headers installed and checked, $(ls "$prefix"/bin/gala-* | wc -l) tools start"
  ;;
export)
  work="$1"; src="$2"; launcher="$3"; shift 3; prefix="$work/prefix"
  dir="$work/downstream"; rm -rf "$dir" "$dir".*.log
  build_downstream "$src/downstream" "$dir" "$launcher" "-DGALA_COMPONENTS=$(IFS=';'; echo "$*")"
  for m in "$@"; do
    "$dir/use_$m" "$work/data" "$src/../.." || fail "use_$m failed"
  done
  echo "install_export: $# components built and run: $*"
  ;;
shard-only)
  work="$1"; src="$2"; launcher="$3"; prefix="$work/prefix"
  dir="$work/shard_only"; rm -rf "$dir" "$dir".*.log "$work/nosuch"*
  build_downstream "$src/shard_only" "$dir" "$launcher"
  # the program links no heavy library, directly or through gala's link interface (a file
  # name or -l flag: folders on the way, e.g. a checkout named after one, do not count)
  heavy='(pcl_|vtk|opencv|hdf5|embree|mujoco|assimp|urdfdom|console_bridge|torch|c10|cgal|gmp|mpfr|boost)'
  link="$(ninja -C "$dir" -t commands shard_only | tail -n 1)"
  if grep -oiE "[^ /]*$heavy[^ /]*( |$)" <<< "$link"; then fail "shard_only links a heavy library (above)"; fi
  if readelf -d "$dir/shard_only" | grep NEEDED | grep -iE "$heavy"; then fail "shard_only needs a heavy library (above)"; fi
  "$dir/shard_only" "$work/data" || fail "shard_only failed"
  # an unknown component is an error naming it
  if cmake -S "$src/shard_only" -B "$work/nosuch" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" \
       -DGALA_INCLUDE_DIR="$prefix/include" -DGALA_COMPONENT=nosuch > "$work/nosuch.log" 2>&1; then
    fail "find_package(gala COMPONENTS nosuch) succeeded"
  fi
  grep -q "no component nosuch in this installation" "$work/nosuch.log" || { cat "$work/nosuch.log" >&2; fail "no message for an unknown component"; }
  echo "install_shard_only: shard alone configures, builds and runs without the heavy packages"
  ;;
*) fail "unknown mode '$mode'" ;;
esac
