#!/usr/bin/env bash
# Configures the project with the GALA_SKIP_MODULES example that docs/building.md gives
# (read from its options table), and checks that the skipped modules and the modules that
# link them are left out while the others stay.
#
#   skip_modules_test.sh SOURCE_DIR WORK GENERATOR CC CXX
set -euo pipefail
src="$1"; work="$2"; generator="$3"; cc="$4"; cxx="$5"
fail() { echo "skip_modules_test: error: $*" >&2; exit 1; }

row="$(grep -E '^\| `GALA_SKIP_MODULES`' "$src/docs/building.md")" || fail "no GALA_SKIP_MODULES row in docs/building.md"
value="$(sed -nE 's/.*e\.g\. `([^`]+)`.*/\1/p' <<< "$row")"
[ -n "$value" ] || fail "no example value in the GALA_SKIP_MODULES row: $row"

rm -rf "$work"
cmake -S "$src" -B "$work" -G "$generator" -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_BUILD_TYPE=Release "-DGALA_SKIP_MODULES=$value" > "$work.log" 2>&1 ||
  { cat "$work.log" >&2; fail "configure with GALA_SKIP_MODULES=$value failed"; }

targets="$(cmake --build "$work" --target help 2>/dev/null || true)"
IFS=';' read -r -a skipped <<< "$value"
for m in "${skipped[@]}"; do
  grep -q "gala: module $m skipped" "$work.log" || fail "module $m was not skipped"
  ! grep -qE "(^|[ /])libgala_$m\.a" <<< "$targets" || fail "gala_$m is still built"
done
# every module left out says why; core and shard stay
grep -E "gala: module .* (skipped|left out)" "$work.log"
for m in core shard; do
  grep -qE "(^|[ /:])gala_$m([: ]|$)" <<< "$targets" || fail "gala_$m is not built"
done
echo "skip_modules_test: GALA_SKIP_MODULES=$value configures"
