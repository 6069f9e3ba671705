#!/usr/bin/python3
"""Exports saved HaMeR / WiLoR outputs of a video to a gala MANO sequence file
(docs/formats/mano-sequence.md). Needs only Debian's python3-numpy and python3-h5py.

usage: hamer_to_mano_seq.py --inputs DIR --out seq.h5 --fps 30
                            [--intrinsics K.npy --image-size W H] [--video V.mp4] [--language TEXT]

DIR holds one file per video frame, <frame>.npz or <frame>.pkl (a dict of numpy arrays
over the B hands detected in that frame): global_orient (B,1,3,3), hand_pose (B,15,3,3),
betas (B,10), pred_cam_t (B,3), is_right (B,), and optionally pred_cam_t_full (B,3),
box_size (B,), pred_keypoints_3d (B,21,3). Frame numbers come from the file names, sorted
numerically; frames without a file or without a hand of one side are invalid for it.
With several detections of one side the largest box (else the first) is kept.

Left hands: both networks run the right MANO model on a horizontally flipped crop. The
left-model parameters are taken as the mirror image, R -> S R S with S = diag(-1, 1, 1)
for all 16 rotations, same betas; translation pred_cam_t_full as saved (the demos already
negate tx for left hands before cam_crop_to_full), else pred_cam_t with x negated. That
this matches the left MANO model exactly is UNCONFIRMED (left_conversion attribute).
"""

import argparse
import os
import pickle
import re
import sys

import numpy as np

S = np.diag([-1.0, 1.0, 1.0])
LEFT_CONVERSION = ("mirrored right-model output: R -> S R S, S = diag(-1,1,1); trans from pred_cam_t_full, "
                   "else pred_cam_t with x negated (UNCONFIRMED)")


class ExportError(Exception):
    pass


def load(path):
    if path.endswith(".npz"):
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    with open(path, "rb") as fh:
        d = pickle.load(fh)
    if not isinstance(d, dict):
        raise ExportError(f"{path}: expected a dict, got {type(d).__name__}")
    return d


def array(d, key, shape, path):
    if key not in d:
        raise ExportError(f"{path}: key '{key}' is missing")
    a = np.asarray(d[key], dtype=np.float64)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("B" if s is None else str(s) for s in shape) + ")"
        raise ExportError(f"{path}: '{key}' has shape {a.shape}, expected {want}")
    if not np.all(np.isfinite(a)):
        raise ExportError(f"{path}: '{key}' holds NaN or Inf")
    return a


def read_frames(folder):
    files = {}
    for name in os.listdir(folder):
        m = re.fullmatch(r"(\d+)\.(npz|pkl|pickle)", name)
        if m:
            files[int(m.group(1))] = os.path.join(folder, name)
    if not files:
        raise ExportError(f"no <frame>.npz or <frame>.pkl files in {folder}")
    return dict(sorted(files.items()))


def export(args):
    import h5py  # late import: --help works without it

    files = read_frames(args.inputs)
    T = max(files) + 1
    out = {side: {"valid": np.zeros(T, np.uint8), "pose": np.zeros((T, 16, 3, 3)), "betas": np.zeros((T, 10)),
                  "trans": np.zeros((T, 3)), "keypoints": np.zeros((T, 21, 3), np.float32), "has_kp": False}
           for side in ("left", "right")}
    trans_frame = set()
    for f, path in files.items():
        d = load(path)
        go = array(d, "global_orient", (None, 1, 3, 3), path)
        B = go.shape[0]
        hp = array(d, "hand_pose", (B, 15, 3, 3), path)
        betas = array(d, "betas", (B, 10), path)
        cam = array(d, "pred_cam_t", (B, 3), path)
        right = array(d, "is_right", (B,), path) > 0.5
        full = array(d, "pred_cam_t_full", (B, 3), path) if "pred_cam_t_full" in d else None
        box = array(d, "box_size", (B,), path) if "box_size" in d else None
        kp3 = array(d, "pred_keypoints_3d", (B, 21, 3), path) if "pred_keypoints_3d" in d else None
        for side, want in (("left", False), ("right", True)):
            idx = [i for i in range(B) if right[i] == want]
            if not idx:
                continue
            i = max(idx, key=lambda j: box[j]) if box is not None else idx[0]
            R = np.concatenate([go[i], hp[i]], axis=0)  # (16, 3, 3), MANO joint order
            if full is not None:
                t = full[i].copy()
                trans_frame.add("full_image")
            else:
                t = cam[i].copy()
                trans_frame.add("crop")
                if not want:
                    t[0] = -t[0]
            kp = kp3[i] if kp3 is not None else None
            if not want:
                R = S @ R @ S
                if kp is not None:
                    kp = kp * np.array([-1.0, 1.0, 1.0])
            o = out[side]
            o["valid"][f], o["pose"][f], o["betas"][f], o["trans"][f] = 1, R, betas[i], t
            if kp is not None:
                o["keypoints"][f] = kp + t  # network keypoints have no translation
                o["has_kp"] = True
    if len(trans_frame) > 1:
        raise ExportError("some frames have pred_cam_t_full and others do not: translations would mix frames")
    tmp = f"{args.out}.tmp-{os.getpid()}"
    with h5py.File(tmp, "w") as h:
        h.attrs["format"] = "gala-mano-sequence"
        h.attrs["format_version"] = np.int32(1)
        h.attrs["fps"] = np.float64(args.fps)
        h.attrs["units"] = "m"
        h.attrs["language"] = args.language
        h.attrs["dataset"] = args.dataset
        h.attrs["episode_id"] = args.episode_id or os.path.basename(os.path.normpath(args.inputs))
        h.attrs["source"] = f"{args.dataset} outputs in {os.path.basename(os.path.normpath(args.inputs))}"
        h.attrs["pose_format"] = "rotmat"
        h.attrs["hand_mean"] = "flat"
        h.attrs["tip_vertices"] = "smplx"
        h.attrs["trans_frame"] = trans_frame.pop() if trans_frame else "full_image"
        h.attrs["left_conversion"] = LEFT_CONVERSION
        if args.video:
            h.attrs["video"] = os.path.relpath(args.video, os.path.dirname(os.path.abspath(args.out)))
        if args.intrinsics:
            K = np.asarray(np.load(args.intrinsics), dtype=np.float64)
            if K.shape != (3, 3):
                raise ExportError(f"{args.intrinsics}: intrinsics have shape {K.shape}, expected (3, 3)")
            g = h.create_group("camera")
            g.create_dataset("intrinsics", data=K)
            if args.image_size:
                g.attrs["width"] = np.int32(args.image_size[0])
                g.attrs["height"] = np.int32(args.image_size[1])
        counts = {}
        for side, o in out.items():
            counts[side] = int(o["valid"].sum())
            if not counts[side]:
                continue
            g = h.create_group(side)
            for key in ("valid", "pose", "betas", "trans"):
                g.create_dataset(key, data=o[key])
            if o["has_kp"]:
                g.create_dataset("keypoints", data=o["keypoints"])
    os.replace(tmp, args.out)
    return T, counts


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--inputs", required=True, help="folder of per-frame <frame>.npz / <frame>.pkl outputs")
    ap.add_argument("--out", required=True, help="output .h5")
    ap.add_argument("--fps", type=float, required=True, help="frame rate of the video, Hz")
    ap.add_argument("--intrinsics", help="3x3 camera matrix (.npy) the translations refer to")
    ap.add_argument("--image-size", type=int, nargs=2, metavar=("W", "H"), help="image size of the intrinsics")
    ap.add_argument("--video", help="the video the outputs were computed on")
    ap.add_argument("--language", default="", help="task instruction")
    ap.add_argument("--dataset", default="hamer", help="dataset name stored in the file (hamer, wilor, ...)")
    ap.add_argument("--episode-id", default="", help="episode id (default: the input folder name)")
    args = ap.parse_args()
    if not args.fps > 0:
        ap.error("--fps must be positive")
    try:
        T, counts = export(args)
    except (ExportError, OSError, pickle.UnpicklingError, ValueError) as e:
        print(f"hamer_to_mano_seq: error: {e}", file=sys.stderr)
        return 1
    print(f"hamer_to_mano_seq: wrote {args.out}: {T} frames, left {counts['left']}, right {counts['right']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
