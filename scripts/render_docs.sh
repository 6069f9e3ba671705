#!/usr/bin/env bash
# Regenerates the pictures of the docs (docs/images/*.png) with gala-render from the
# built-in example dataset that gala-make-example writes. Needs a build (cmake --build
# build --target gala-render gala-make-example); the same build gives the same pictures.
#
#   scripts/render_docs.sh [BUILD_DIR]     (default: $GALA_BUILD_DIR or build/)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${1:-${GALA_BUILD_DIR:-$root/build}}/bin"
for t in gala-render gala-make-example; do
  [ -x "$bin/$t" ] || { echo "render_docs: error: no $bin/$t (build the targets gala-render gala-make-example)" >&2; exit 1; }
done
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
out="$root/docs/images"
mkdir -p "$out"
data="$work/example"
"$bin/gala-make-example" "$data" --grippers 2 --hands 2 --images > /dev/null

# README: an episode over time (the left hand is missing for the middle third: frames 10-19)
"$bin/gala-render" sheet "$data" "$out/hand-episode-sheet.png" -e hand-000 --frames 0,6,12,16,22,29 \
  --columns 3 --panel-px 128
# README: one start-goal pair of both hands through normalisation and augmentation
"$bin/gala-render" pair "$data" "$out/hand-pair.png" --index 40 --seed 1 --panel-px 150
# docs/frames.md: the common frame of each embodiment, seen from +z (x right, y up) and obliquely
"$bin/gala-render" grid "$data" "$out/common-frame-top.png" --view top --camera none --panel-px 200
"$bin/gala-render" grid "$data" "$out/common-frame-oblique.png" --camera none --panel-px 200
ls -l "$out"/*.png | awk '{ printf "render_docs: %s (%d KiB)\n", $NF, $5 / 1024 }'
