#!/usr/bin/env bash
# The main job on built-in example data: write a small example dataset of synthetic
# gripper and two-hand episodes, check it, summarise it, and export one frame's clouds.
#
#   examples/quickstart.sh BIN_DIR OUT_DIR
set -euo pipefail
bin="${1:?usage: quickstart.sh BIN_DIR OUT_DIR}"
out="${2:?usage: quickstart.sh BIN_DIR OUT_DIR}"
rm -rf "$out"
mkdir -p "$out"

echo "== 1. write the example dataset"
"$bin/gala-make-example" "$out/dataset" --grippers 4 --hands 4 --frames 30 --images

echo "== 2. check it"
"$bin/gala-check" --quiet "$out/dataset"

echo "== 3. summarise it"
"$bin/gala-inspect" "$out/dataset"
"$bin/gala-inspect" "$out/dataset" --episode hand-000

echo "== 4. export frame 0 of hand-000 (both hands) for a point-cloud viewer"
"$bin/gala-inspect" "$out/dataset" --episode hand-000 --frame 0 --left-offset 0.25 --export "$out/hand-000-frame0.ply"
echo "done: dataset in $out/dataset, cloud in $out/hand-000-frame0.ply"
