#!/usr/bin/python3
"""Tests scripts/hamer_to_mano_seq.py on fake saved HaMeR/WiLoR outputs (per-frame dicts of
numpy arrays, .npz and .pkl, a frame with two hands, a frame with only a left hand), checks
the left-hand mirroring, then converts the result with `gala-convert mano --synthetic-mano`.
Exits 77 (skipped) when h5py is missing."""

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


def rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def output(f, sides):
    B = len(sides)
    go = np.stack([rot([1, 2, 0.5 + f], 0.3 + 0.1 * i)[None] for i in range(B)])
    hp = np.stack([np.stack([rot([0, 0, 1], 0.05 * j + 0.02 * f) for j in range(15)]) for _ in range(B)])
    return {"global_orient": go.astype(np.float32), "hand_pose": hp.astype(np.float32),
            "betas": np.tile(np.linspace(0, 0.9, 10), (B, 1)),
            "pred_cam_t": np.array([[0.02 * (i + 1), -0.01, 0.6] for i in range(B)]),
            "is_right": np.array([1.0 if s == "right" else 0.0 for s in sides]),
            "pred_keypoints_3d": np.tile(np.arange(63, dtype=np.float32).reshape(1, 21, 3) * 1e-3, (B, 1, 1))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--script", required=True)
    ap.add_argument("--tools-dir", required=True)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        src = os.path.join(d, "clip7")
        os.makedirs(src)
        outs = {0: output(0, ["right", "left"]), 1: output(1, ["left"]), 3: output(3, ["right"])}
        np.savez(os.path.join(src, "0.npz"), **outs[0])
        with open(os.path.join(src, "1.pkl"), "wb") as fh:
            pickle.dump(outs[1], fh)
        np.savez(os.path.join(src, "3.npz"), **outs[3])
        out = os.path.join(d, "seq.h5")
        cmd = ["/usr/bin/python3", a.script, "--inputs", src, "--out", out, "--fps", "30"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        S = np.diag([-1.0, 1, 1])
        with h5py.File(out, "r") as h:
            assert h.attrs["pose_format"] == "rotmat" and h.attrs["tip_vertices"] == "smplx"
            assert "UNCONFIRMED" in h.attrs["left_conversion"]
            assert h.attrs["trans_frame"] == "crop"
            assert h.attrs["episode_id"] == "clip7"
            assert list(h["right/valid"][:]) == [1, 0, 0, 1]
            assert list(h["left/valid"][:]) == [1, 1, 0, 0]
            o = outs[0]
            assert np.allclose(h["right/pose"][0, 0], o["global_orient"][0, 0], atol=1e-6)
            assert np.allclose(h["right/pose"][0, 5], o["hand_pose"][0, 4], atol=1e-6)
            # left: mirrored rotations, x of the crop translation negated
            assert np.allclose(h["left/pose"][0, 0], S @ o["global_orient"][1, 0] @ S, atol=1e-6)
            assert np.allclose(h["left/pose"][0, 3], S @ o["hand_pose"][1, 2] @ S, atol=1e-6)
            assert np.allclose(h["left/trans"][0], [-0.04, -0.01, 0.6])
            assert np.allclose(h["right/trans"][0], [0.02, -0.01, 0.6])
            kp = o["pred_keypoints_3d"][1] * np.array([-1, 1, 1]) + np.array([-0.04, -0.01, 0.6])
            assert np.allclose(h["left/keypoints"][0], kp, atol=1e-6)
        conv = [os.path.join(a.tools_dir, "gala-convert"), "mano", out, "-o", os.path.join(d, "ds"),
                "--synthetic-mano", "-q"]
        r = subprocess.run(conv, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr
        # pred_cam_t_full is used as saved
        full = dict(outs[3], pred_cam_t_full=np.array([[0.3, 0.2, 5.0]]))
        np.savez(os.path.join(src, "3.npz"), **full)
        for f in (0, 1):
            os.remove(os.path.join(src, f"{f}.npz" if f == 0 else "1.pkl"))
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        with h5py.File(out, "r") as h:
            assert h.attrs["trans_frame"] == "full_image"
            assert np.allclose(h["right/trans"][3], [0.3, 0.2, 5.0])
            assert "left" not in h
        # a wrong shape is named
        bad = dict(outs[3], hand_pose=np.zeros((1, 16, 3, 3)))
        np.savez(os.path.join(src, "3.npz"), **bad)
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 1 and "'hand_pose' has shape (1, 16, 3, 3), expected (1, 15, 3, 3)" in r.stderr, r.stderr
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
