#!/usr/bin/python3
"""numpy peer of human_bench's BM_HandFrame/pose_blend:1/fps_oversample:0.

The same per-frame work as HandCloudSampler::compute, written as a numpy user would (vectorised,
no Python loop over vertices or samples): forward kinematics of the 16 joints (one batched
step per tree level), the hand frame from the wrist and the index, middle and pinky MCPs, pose
blend shapes (posedirs · flat(R − I)), linear blend skinning of the 778 vertices straight into
the wrist frame, the 1024 fixed barycentric samples, the 21 keypoints (tips skinned in the camera
frame) and the native action. The shape (v_shaped, rest joints) is computed once per episode, as
the C++ workspace caches it. Model, samples, frames and the C++ outputs come from
`build/bench/human_peer_export DIR`; the script checks its points and actions against the C++
ones before timing.

    build/bench/human_peer_export /tmp/peer
    taskset -c 0 /usr/bin/python3 bench/human/mano_numpy_peer.py /tmp/peer
    taskset -c 0 build/bench/human_bench --benchmark_filter='BM_HandFrame/pose_blend:1/fps_oversample:0'

Two forms are timed: one frame per call, as BM_HandFrame calls HandCloudSampler::compute, and a
whole episode per call (every step batched over the frames), which is how numpy is best used on a
sequence. Rates are per CPU second (Google Benchmark's default) and per wall second. Needs only
Debian's python3-numpy; BLAS threads are pinned to one (one core, as the C++ figure).
"""

import argparse
import math
import os
import sys
import time

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402  (after the thread settings)

# OpenPose order from MANO order (16 joints + 5 tips), as kManoToOpenPose
MANO_TO_OPENPOSE = [0, 13, 14, 15, 16, 1, 2, 3, 17, 4, 5, 6, 18, 10, 11, 12, 19, 7, 8, 9, 20]
LEVELS = [np.array([1, 4, 7, 10, 13]), np.array([2, 5, 8, 11, 14]), np.array([3, 6, 9, 12, 15])]


def cross(a, b):
    """a × b for two 3-vectors (np.cross costs ~20 µs per call on small inputs)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def axis_angle(R):
    """Rotation matrix → axis-angle (radians), as axis_angle_from_rotation away from π."""
    c = min(max((R[0, 0] + R[1, 1] + R[2, 2] - 1.0) * 0.5, -1.0), 1.0)
    angle = math.acos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-6:
        return 0.5 * v
    return v * (angle / (2.0 * math.sin(angle)))


class HandCloudPeer:
    def __init__(self, folder, dtype):
        def load(name):
            return np.load(os.path.join(folder, name + ".npy"))

        self.dtype = dtype
        self.v_template = load("v_template")  # V×3, metres
        V = self.v_template.shape[0]
        self.shapedirs = load("shapedirs").reshape(3 * V, -1)  # (3V)×10
        # 135×(3V), transposed: f @ posedirsᵀ is the fastest OpenBLAS matrix-vector form here
        self.posedirs_t = np.ascontiguousarray(load("posedirs").reshape(3 * V, -1).T.astype(dtype))
        self.j_regressor = load("j_regressor")  # 16×V
        self.weights = np.ascontiguousarray(load("weights").astype(dtype))  # V×16
        self.parents = load("parents")
        self.tips = load("tip_vertices")
        faces = load("faces")
        corners = faces[load("sample_face")]  # N×3 vertex ids
        bary = load("sample_barycentric").astype(dtype)  # N×3
        self.corners = [np.ascontiguousarray(corners[:, k]) for k in range(3)]
        self.bary = [np.ascontiguousarray(bary[:, k : k + 1]) for k in range(3)]
        self.tip_weights = load("weights")[self.tips]  # 5×16, double like the C++ tips
        self.cached_betas = None

    def shape(self, betas):
        V = self.v_template.shape[0]
        self.v_shaped = self.v_template + (self.shapedirs @ betas).reshape(V, 3)
        self.J = self.j_regressor @ self.v_shaped
        self.v_shaped_d = self.v_shaped.astype(self.dtype)
        self.J_rel = self.J.copy()
        self.J_rel[1:] -= self.J[self.parents[1:]]
        self.cached_betas = betas.copy()

    def frame(self, R, betas, trans):
        """R: 16×3×3 local rotations; returns points (N×3, wrist frame), action, T_camera_wrist."""
        if self.cached_betas is None or not np.array_equal(betas, self.cached_betas):
            self.shape(betas)
        # forward kinematics, camera frame: G_j = G_parent · [R_j | J_j − J_parent]
        GR = np.empty((16, 3, 3))
        Gt = np.empty((16, 3))
        GR[0] = R[0]
        Gt[0] = self.J[0] + trans
        for level in LEVELS:
            p = self.parents[level]
            GR[level] = GR[p] @ R[level]
            Gt[level] = (GR[p] @ self.J_rel[level][:, :, None])[:, :, 0] + Gt[p]
        # hand frame: +x wrist → middle MCP, +z (index − wrist) × (pinky − wrist) made orthogonal
        wrist = Gt[0]
        x = Gt[4] - wrist
        x /= np.linalg.norm(x)
        zh = cross(Gt[1] - wrist, Gt[7] - wrist)
        z = zh - zh.dot(x) * x
        z /= np.linalg.norm(z)
        R_cw = np.stack([x, cross(z, x), z], axis=1)
        R_wc = R_cw.T
        # skinning transforms A_j = T_wrist_camera · G_j · [I | −J_j] (3×4), blended per vertex
        t_rest = Gt - (GR @ self.J[:, :, None])[:, :, 0]  # camera frame
        A = np.empty((16, 3, 4))
        A[:, :, :3] = R_wc @ GR
        A[:, :, 3] = (t_rest - wrist) @ R_cw
        f = (R[1:] - np.eye(3)).reshape(-1).astype(self.dtype)
        v_posed = (self.v_shaped_d.reshape(-1) + f @ self.posedirs_t).reshape(-1, 3)
        M = (self.weights @ A.reshape(16, 12).astype(self.dtype)).reshape(-1, 3, 4)
        verts = np.einsum("vij,vj->vi", M[:, :, :3], v_posed) + M[:, :, 3]
        c, b = self.corners, self.bary
        points = np.take(verts, c[0], axis=0) * b[0] + np.take(verts, c[1], axis=0) * b[1]
        points += np.take(verts, c[2], axis=0) * b[2]
        # keypoints: joints, then the tips skinned in double in the camera frame
        Mt = (self.tip_weights @ np.concatenate([GR, t_rest[:, :, None]], axis=2).reshape(16, 12)).reshape(5, 3, 4)
        vt = v_posed[self.tips].astype(np.float64)
        tips = (Mt[:, :, :3] @ vt[:, :, None])[:, :, 0] + Mt[:, :, 3]
        keypoints = np.concatenate([Gt, tips])[MANO_TO_OPENPOSE]
        keypoints_wrist = (keypoints - wrist) @ R_cw
        action = np.concatenate([wrist, axis_angle(R_cw), keypoints_wrist[1:].reshape(-1)]).astype(np.float32)
        T = np.eye(4)
        T[:3, :3] = R_cw
        T[:3, 3] = wrist
        return points.astype(np.float32), action, T

    def sequence(self, R, betas, trans):
        """The same for T frames of one episode at once (R: T×16×3×3, trans: T×3, one betas)."""
        if self.cached_betas is None or not np.array_equal(betas, self.cached_betas):
            self.shape(betas)
        T = R.shape[0]
        GR = np.empty((T, 16, 3, 3))
        Gt = np.empty((T, 16, 3))
        GR[:, 0] = R[:, 0]
        Gt[:, 0] = self.J[0] + trans
        for level in LEVELS:
            p = self.parents[level]
            GR[:, level] = GR[:, p] @ R[:, level]
            Gt[:, level] = np.einsum("tnij,nj->tni", GR[:, p], self.J_rel[level]) + Gt[:, p]
        wrist = Gt[:, 0]
        x = Gt[:, 4] - wrist
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        zh = np.cross(Gt[:, 1] - wrist, Gt[:, 7] - wrist)
        z = zh - np.einsum("ti,ti->t", zh, x)[:, None] * x
        z /= np.linalg.norm(z, axis=1, keepdims=True)
        R_cw = np.stack([x, np.cross(z, x), z], axis=2)
        t_rest = Gt - np.einsum("tnij,nj->tni", GR, self.J)
        A = np.empty((T, 16, 3, 4))
        A[..., :3] = np.swapaxes(R_cw, 1, 2)[:, None] @ GR
        A[..., 3] = np.einsum("tnj,tjk->tnk", t_rest - wrist[:, None], R_cw)
        f = (R[:, 1:] - np.eye(3)).reshape(T, -1).astype(self.dtype)
        v_posed = (self.v_shaped_d.reshape(-1) + f @ self.posedirs_t).reshape(T, -1, 3)
        M = (self.weights @ A.reshape(T, 16, 12).astype(self.dtype)).reshape(T, -1, 3, 4)
        verts = np.einsum("tvij,tvj->tvi", M[..., :3], v_posed) + M[..., 3]
        c, b = self.corners, self.bary
        points = np.take(verts, c[0], axis=1) * b[0] + np.take(verts, c[1], axis=1) * b[1]
        points += np.take(verts, c[2], axis=1) * b[2]
        Mt = (self.tip_weights @ np.concatenate([GR, t_rest[..., None]], axis=3).reshape(T, 16, 12)).reshape(T, 5, 3, 4)
        vt = v_posed[:, self.tips].astype(np.float64)
        tips = np.einsum("tkij,tkj->tki", Mt[..., :3], vt) + Mt[..., 3]
        keypoints = np.concatenate([Gt, tips], axis=1)[:, MANO_TO_OPENPOSE]
        keypoints_wrist = np.einsum("tkj,tji->tki", keypoints - wrist[:, None], R_cw)
        aa = np.stack([axis_angle(R_cw[t]) for t in range(T)])
        action = np.concatenate([wrist, aa, keypoints_wrist[:, 1:].reshape(T, -1)], axis=1).astype(np.float32)
        Tcw = np.tile(np.eye(4), (T, 1, 1))
        Tcw[:, :3, :3] = R_cw
        Tcw[:, :3, 3] = wrist
        return points.astype(np.float32), action, Tcw


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folder", help="output of build/bench/human_peer_export")
    ap.add_argument("--dtype", choices=["float32", "float64"], default="float32",
                    help="vertex-array precision (the C++ skins in float)")
    ap.add_argument("--seconds", type=float, default=3.0, help="timing length per mode")
    args = ap.parse_args()
    peer = HandCloudPeer(args.folder, np.dtype(args.dtype))
    load = lambda n: np.load(os.path.join(args.folder, n + ".npy"))  # noqa: E731
    rot, betas, trans = load("rotations"), load("betas"), load("trans")
    ref = (load("cpp_points"), load("cpp_action"), load("cpp_T_camera_wrist"))
    frames = rot.shape[0]
    assert (betas == betas[0]).all(), "one shape per episode"
    # the outputs first: both forms must give what the C++ gives (float rounding)
    per_frame = [peer.frame(rot[i], betas[i], trans[i]) for i in range(frames)]
    batched = peer.sequence(rot, betas[0], trans)
    for name, out in (("per frame", [np.stack(x) for x in zip(*per_frame)]), ("sequence", batched)):
        d = [float(np.abs(o - r).max()) for o, r in zip(out, ref)]
        print(f"{name}: max |numpy - C++| points {d[0]:.2e} m, action {d[1]:.2e}, T_camera_wrist {d[2]:.2e}")
        if d[0] > 1e-5 or d[1] > 1e-5 or d[2] > 1e-9:
            print("the peer does not compute what the C++ does", file=sys.stderr)
            return 1

    def rate(step):
        n = 0
        cpu, wall = time.process_time(), time.perf_counter()
        while time.perf_counter() - wall < args.seconds:
            step()
            n += frames
        return n / (time.process_time() - cpu), n / (time.perf_counter() - wall)

    modes = {
        "per frame (as BM_HandFrame)": lambda: [peer.frame(rot[i], betas[i], trans[i]) for i in range(frames)],
        f"whole sequence of {frames} frames at once": lambda: peer.sequence(rot, betas[0], trans),
    }
    print(f"numpy {np.__version__}, {args.dtype}, one BLAS thread")
    for name, step in modes.items():
        cpu_rate, wall_rate = rate(step)
        print(f"  {name}: {cpu_rate:.0f} hand-frames/s per CPU second ({1e6 / cpu_rate:.1f} us), {wall_rate:.0f} wall")
    return 0


if __name__ == "__main__":
    sys.exit(main())
