#!/usr/bin/python3
"""Exports one HOI4D sequence's hand poses to a gala MANO sequence file
(docs/formats/mano-sequence.md). Needs only Debian's python3-numpy and python3-h5py.

usage: hoi4d_to_mano_seq.py --handpose HOI4D/handpose --seq ZY2021.../H1/C1/N19/S100/s02/T1
                            --out seq.h5 [--intrinsics camera_params/<id>/intrin.npy]
                            [--video HOI4D/.../align_rgb/image.mp4] [--language TEXT]

Reads refinehandpose_{right,left}/<seq>/<frame>.pickle (plain dicts: poseCoeff 48 axis-angle,
beta 10, trans 3 in metres in the camera frame, kps2D 21x2). Frame names need not be
zero-padded: they are sorted numerically; a frame missing for one hand is stored as
invalid. Pose is written as axis_angle with hand_mean "flat" and manopth tip vertices
(the official HOI4D recipe: manopth ManoLayer(use_pca=False, flat_hand_mean=True)).
"""

import argparse
import os
import pickle
import re
import sys

import numpy as np

FPS = 15.0  # HOI4D align_rgb/image.mp4 decoded at 15 fps


class ExportError(Exception):
    pass


def frame_number(name):
    m = re.fullmatch(r"(\d+)\.pickle", name)
    return int(m.group(1)) if m else None


def read_side(folder):
    """{frame: (pose48, beta10, trans3, kps2d)} for one hand; {} when the folder is absent."""
    out = {}
    if not os.path.isdir(folder):
        return out
    for name in os.listdir(folder):
        f = frame_number(name)
        if f is None:
            continue
        path = os.path.join(folder, name)
        with open(path, "rb") as fh:
            d = pickle.load(fh)
        if not isinstance(d, dict):
            raise ExportError(f"{path}: expected a dict, got {type(d).__name__}")
        vals = []
        for key, n in (("poseCoeff", 48), ("beta", 10), ("trans", 3)):
            if key not in d:
                raise ExportError(f"{path}: key '{key}' is missing")
            a = np.asarray(d[key], dtype=np.float64).reshape(-1)
            if a.size != n:
                raise ExportError(f"{path}: '{key}' has {a.size} values, expected {n}")
            if not np.all(np.isfinite(a)):
                raise ExportError(f"{path}: '{key}' holds NaN or Inf")
            vals.append(a)
        kps = np.asarray(d.get("kps2D", np.full((21, 2), np.nan)), dtype=np.float64)
        if kps.size != 42:
            raise ExportError(f"{path}: 'kps2D' has {kps.size} values, expected 21x2")
        vals.append(kps.reshape(21, 2))
        out[f] = tuple(vals)
    return out


def export(args):
    import h5py  # late import: --help works without it

    sides = {}
    for side in ("left", "right"):
        sides[side] = read_side(os.path.join(args.handpose, f"refinehandpose_{side}", args.seq))
    frames = sorted(set(sides["left"]) | set(sides["right"]))
    if not frames:
        raise ExportError(f"no hand pose pickles for sequence '{args.seq}' under {args.handpose}")
    T = frames[-1] + 1  # frame numbers index the 15 fps video from 0
    tmp = f"{args.out}.tmp-{os.getpid()}"
    with h5py.File(tmp, "w") as h:
        h.attrs["format"] = "gala-mano-sequence"
        h.attrs["format_version"] = np.int32(1)
        h.attrs["fps"] = np.float64(FPS)
        h.attrs["units"] = "m"
        h.attrs["language"] = args.language
        h.attrs["dataset"] = "hoi4d"
        h.attrs["episode_id"] = args.episode_id or args.seq.strip("/").replace("/", "_")
        h.attrs["source"] = f"HOI4D handpose {args.seq}"
        h.attrs["pose_format"] = "axis_angle"
        h.attrs["hand_mean"] = "flat"
        h.attrs["tip_vertices"] = "manopth"
        if args.video:
            h.attrs["video"] = os.path.relpath(args.video, os.path.dirname(os.path.abspath(args.out)))
        if args.intrinsics:
            K = np.asarray(np.load(args.intrinsics), dtype=np.float64)
            if K.shape != (3, 3):
                raise ExportError(f"{args.intrinsics}: intrinsics have shape {K.shape}, expected (3, 3)")
            g = h.create_group("camera")
            g.create_dataset("intrinsics", data=K)
            g.attrs["width"] = np.int32(1920)
            g.attrs["height"] = np.int32(1080)
        for side, poses in sides.items():
            if not poses:
                continue  # this hand never appears: no group
            valid = np.zeros(T, np.uint8)
            pose = np.zeros((T, 48))
            betas = np.zeros((T, 10))
            trans = np.zeros((T, 3))
            kps = np.full((T, 21, 2), np.nan, np.float32)
            for f, (p, b, t, k) in poses.items():
                valid[f], pose[f], betas[f], trans[f], kps[f] = 1, p, b, t, k
            g = h.create_group(side)
            g.create_dataset("valid", data=valid)
            g.create_dataset("pose", data=pose)
            g.create_dataset("betas", data=betas)
            g.create_dataset("trans", data=trans)
            g.create_dataset("keypoints_2d", data=kps)
    os.replace(tmp, args.out)
    return T, {s: len(p) for s, p in sides.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--handpose", required=True, help="HOI4D handpose folder (holds refinehandpose_right/left)")
    ap.add_argument("--seq", required=True, help="sequence path below refinehandpose_<side>/")
    ap.add_argument("--out", required=True, help="output .h5")
    ap.add_argument("--intrinsics", help="camera_params/<camera id>/intrin.npy (3x3)")
    ap.add_argument("--video", help="align_rgb/image.mp4 of the sequence")
    ap.add_argument("--language", default="", help="task instruction")
    ap.add_argument("--episode-id", default="", help="episode id (default: the sequence path with _)")
    args = ap.parse_args()
    try:
        T, counts = export(args)
    except (ExportError, OSError, pickle.UnpicklingError) as e:
        print(f"hoi4d_to_mano_seq: error: {e}", file=sys.stderr)
        return 1
    print(f"hoi4d_to_mano_seq: wrote {args.out}: {T} frames, left {counts['left']}, right {counts['right']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
