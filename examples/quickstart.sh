#!/usr/bin/env bash
# The main job on built-in example data, end to end: write a small example dataset of
# synthetic gripper and two-hand episodes, convert a batch of raw inputs as two --part
# jobs, check and summarise the shards, export one frame's clouds, train the reference
# latent-action model (geometric and visual branch) for a few steps, write its latent
# codes and probe them for fine-grained motion.
#
#   examples/quickstart.sh BIN_DIR OUT_DIR [SOURCE_DIR]
set -euo pipefail
bin="${1:?usage: quickstart.sh BIN_DIR OUT_DIR [SOURCE_DIR]}"
out="${2:?usage: quickstart.sh BIN_DIR OUT_DIR [SOURCE_DIR]}"
src="${3:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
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

echo "== 5. a batch conversion split into two jobs, then merged and checked"
mkdir -p "$out/raw"
for i in 0 1 2 3 4 5; do echo "gripper 20" > "$out/raw/grip-$i.txt"; echo "hand 20" > "$out/raw/hand-$i.txt"; done
"$bin/gala-convert" synthetic "$out/raw/*.txt" -o "$out/batch" --group-size 4 --part 0/2 --quiet
"$bin/gala-convert" synthetic "$out/raw/*.txt" -o "$out/batch" --group-size 4 --part 1/2 --quiet
"$bin/gala-convert" merge "$out/batch"
"$bin/gala-check" --quiet "$out/batch"

if [ -x "$bin/gala-train" ]; then
  echo "== 6. train the reference latent-action model for a few steps (CPU)"
  "$bin/gala-train" "$src/examples/train_tiny.yaml" --dataset "$out/dataset" --output "$out/run" --steps 40 --quiet
  tail -n 1 "$out/run/log.jsonl" 2>/dev/null || true
  echo "== 7. write the latent codes of every start frame"
  "$bin/gala-encode" "$out/run/checkpoints/final.pt" "$out/dataset" --horizon 10 --quiet
  echo "== 8. probe the frozen latents for fine-grained motion (state + image + hand)"
  "$bin/gala-probe" "$out/dataset" --codes "$out/dataset/latent-codes-h10.glc" \
    --codes "$out/dataset/latent-codes-h10.visual.glc" --seeds 3 --epochs 50 --quiet
fi
py="$src/.venv/bin/python"
if [ -x "$py" ] && "$py" -c "import gala" 2>/dev/null; then
  echo "== 9. the same dataset from Python (the gala package, docs/python.md)"
  "$py" "$src/examples/python_quickstart.py" "$out/dataset" "$src/examples/train_tiny.yaml"
fi
echo "done: dataset in $out/dataset, cloud in $out/hand-000-frame0.ply"
