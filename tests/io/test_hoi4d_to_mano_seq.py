#!/usr/bin/python3
"""Tests scripts/hoi4d_to_mano_seq.py on fake HOI4D hand-pose pickles (plain dicts of numpy
arrays, unpadded frame names, a frame with only the left hand), then converts the result
with `gala-convert mano --synthetic-mano`. Exits 77 (skipped) when h5py is missing."""

import argparse
import os
import pickle
import subprocess
import sys
import tempfile

import numpy as np

try:
    import h5py
except ImportError:
    print("h5py not available: skipped")
    sys.exit(77)


def pose(f, side):
    rng = np.random.default_rng(10 * f + side)
    return {"poseCoeff": rng.normal(0, 0.2, 48).astype(np.float32), "beta": np.linspace(-0.5, 0.5, 10),
            "trans": np.array([0.1 * side - 0.05, 0.02 * f, 0.5]), "kps2D": rng.uniform(0, 1000, (21, 2))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--script", required=True)
    ap.add_argument("--tools-dir", required=True)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        seq = "ZY20210800001/H1/C1/N19/S100/s02/T1"
        root = os.path.join(d, "handpose")
        frames = {"right": [0, 1, 2, 10], "left": [0, 2, 3, 10]}  # 3 only left, 1 only right
        for side, fs in frames.items():
            folder = os.path.join(root, f"refinehandpose_{side}", seq)
            os.makedirs(folder)
            for f in fs:
                with open(os.path.join(folder, f"{f}.pickle"), "wb") as fh:
                    pickle.dump(pose(f, side == "right"), fh)
        np.save(os.path.join(d, "intrin.npy"), np.array([[1000.0, 0, 960], [0, 1001.0, 540], [0, 0, 1]]))
        out = os.path.join(d, "out", "seq.h5")
        os.makedirs(os.path.dirname(out))
        cmd = ["/usr/bin/python3", a.script, "--handpose", root, "--seq", seq, "--out", out,
               "--intrinsics", os.path.join(d, "intrin.npy"), "--language", "open the laptop"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        with h5py.File(out, "r") as h:
            assert h.attrs["format"] == "gala-mano-sequence"
            assert h.attrs["pose_format"] == "axis_angle" and h.attrs["hand_mean"] == "flat"
            assert h.attrs["tip_vertices"] == "manopth"
            assert float(h.attrs["fps"]) == 15.0
            assert h.attrs["language"] == "open the laptop"
            assert h.attrs["episode_id"] == seq.replace("/", "_")
            assert list(h["right/valid"][:]) == [1, 1, 1] + [0] * 7 + [1], h["right/valid"][:]
            assert list(h["left/valid"][:]) == [1, 0, 1, 1] + [0] * 6 + [1]
            assert np.allclose(h["left/pose"][3], pose(3, 0)["poseCoeff"])
            assert np.allclose(h["right/trans"][10], pose(10, 1)["trans"])
            assert np.allclose(h["right/betas"][2], np.linspace(-0.5, 0.5, 10))
            assert h["left/keypoints_2d"].shape == (11, 21, 2)
            assert np.allclose(h["camera/intrinsics"][:], np.load(os.path.join(d, "intrin.npy")))
        # the C++ reader and converter accept it
        conv = [os.path.join(a.tools_dir, "gala-convert"), "mano", out, "-o", os.path.join(d, "ds"),
                "--synthetic-mano", "-q"]
        r = subprocess.run(conv, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr
        # a bad pickle is named
        with open(os.path.join(root, "refinehandpose_right", seq, "4.pickle"), "wb") as fh:
            pickle.dump({"poseCoeff": np.zeros(45), "beta": np.zeros(10), "trans": np.zeros(3)}, fh)
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 1 and "4.pickle: 'poseCoeff' has 45 values, expected 48" in r.stderr, r.stderr
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
