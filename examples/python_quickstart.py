#!/usr/bin/env python3
"""The example dataset from Python (docs/python.md): its episodes, one cloud as a
zero-copy view, gala-train's first pair batch, and the latent codes when gala-encode
wrote them.

    .venv/bin/python examples/python_quickstart.py DATASET [TRAIN_CONFIG]
"""

import pathlib
import sys

import numpy as np

import gala


def main(dataset, config=None):
    ds = gala.Dataset(dataset)
    print(f"{len(ds)} episodes, {sum(ep.num_frames for ep in ds)} frames:",
          ", ".join(f"{e['id']} ({e['embodiment']})" for e in ds.manifest["episodes"][:4]), "...")
    ep = ds.episode("hand-000")
    xyz = ep.points(0, "right")
    print(f"{ep.id} frame 0, right hand: {xyz.shape[0]} points, extent "
          f"{[round(float(v), 3) for v in np.ptp(xyz, axis=0)]} m in the wrist frame; valid on "
          f"{int(ep.valid('left').sum())}/{ep.num_frames} frames left, {int(ep.valid('right').sum())} right")
    try:
        from gala.torch import PairDataset
    except ImportError:
        print("PyTorch is not installed: no pair batch")
    else:
        pairs = PairDataset(ds, config)
        b = pairs.batch(0)
        print(f"pair batch 0 (gala-train's step 0): start {tuple(b['start'].shape)}, "
              f"{int(b['valid'].sum())} valid hand branches of {b['valid'].numel()}")
    codes_path = pathlib.Path(dataset) / "latent-codes-h10.glc"
    if codes_path.exists():
        codes = gala.LatentCodes(codes_path)
        c = codes["hand-000"]
        print(f"latent codes of hand-000 (horizon {codes.horizon}): {c.shape[1]} per start frame, "
              f"first start {c[0].tolist()}")


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    main(*sys.argv[1:])
