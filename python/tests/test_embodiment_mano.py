"""gala.Embodiment and gala.Mano give the clouds gala-convert writes."""

import pathlib

import numpy as np
import pytest

import gala
from conftest import run_tool

ROOT = pathlib.Path(__file__).resolve().parents[2]
XHAND = ROOT / "embodiments" / "xhand_right"


def test_embodiment_joints_and_limits():
    e = gala.Embodiment(XHAND)
    assert e.name == "xhand_right" and e.kind == "dexterous_hand" and e.sides == ["right"]
    assert len(e.joint_names) == 12 and "right_hand_index_joint1" in e.joint_names
    limits = e.joint_limits
    assert limits.shape == (12, 2) and (limits[:, 0] < limits[:, 1]).all()
    assert ((e.neutral >= limits[:, 0]) & (e.neutral <= limits[:, 1])).all()
    assert e.part_names("right")[0] == "right_hand_link"


def test_embodiment_clouds_equal_gala_convert_joints(tmp_path):
    e = gala.Embodiment(XHAND)
    limits = e.joint_limits
    rows = [limits[:, 0] + f * (limits[:, 1] - limits[:, 0]) for f in (0.1, 0.5, 0.9)]
    log = tmp_path / "log.csv"
    log.write_text("time," + ",".join(e.joint_names) + "\n" +
                   "".join(f"{0.05 * i}," + ",".join(repr(float(v)) for v in row) + "\n" for i, row in enumerate(rows)))
    run_tool("gala-convert", "joints", log, "-o", tmp_path / "out", "-e", XHAND)
    ep = gala.Dataset(tmp_path / "out")[0]
    for f, row in enumerate(rows):
        xyz, parts = e.cloud(row, "right")
        assert xyz.shape == (1024, 3) and xyz.dtype == np.float32
        np.testing.assert_array_equal(xyz, ep.points(f, "right"))
        np.testing.assert_array_equal(parts, ep.parts(f, "right"))
    # the fingers move between the first and the last pose, the palm does not
    first, _ = e.cloud(rows[0], "right")
    last, _ = e.cloud(dict(zip(e.joint_names, rows[2])), "right")
    palm = parts == 0
    np.testing.assert_allclose(first[palm], last[palm], atol=1e-6)
    assert np.abs(first[~palm] - last[~palm]).max() > 0.01


def test_embodiment_errors_name_the_joint_or_file(tmp_path):
    e = gala.Embodiment(XHAND)
    q = e.joint_limits[:, 1] + 0.5
    with pytest.raises(gala.InvalidArgumentError) as err:
        e.cloud(q, "right")
    assert e.joint_names[0] in str(err.value)
    xyz, _ = e.cloud(q, "right", check_limits=False)  # beyond the limits on request
    assert np.isfinite(xyz).all()
    with pytest.raises(gala.InvalidArgumentError):
        e.cloud(q[:3], "right")
    with pytest.raises(gala.InvalidArgumentError):
        e.cloud(e.neutral, "left")
    with pytest.raises(gala.NotFoundError):
        e.cloud({"no_such_joint": 0.1}, "right")
    with pytest.raises(gala.NotFoundError) as err:
        gala.Embodiment(tmp_path / "missing")
    assert "missing" in err.value.path


def write_mano_sequence(path, pose, betas, trans, fps=30.0):
    h5py = pytest.importorskip("h5py")
    T = pose.shape[0]
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "gala-mano-sequence"
        f.attrs["format_version"] = 1
        f.attrs["fps"] = fps
        f.attrs["pose_format"] = "axis_angle"
        f.attrs["hand_mean"] = "flat"
        f.attrs["episode_id"] = "seq-0"
        g = f.create_group("right")
        g["valid"] = np.ones(T, dtype=np.uint8)
        g["pose"] = pose
        g["betas"] = betas
        g["trans"] = trans


def test_mano_clouds_equal_gala_convert_mano(tmp_path):
    rng = np.random.default_rng(3)
    T = 4
    pose = rng.normal(scale=0.3, size=(T, 48))
    betas = rng.normal(scale=0.5, size=(1, 10))
    trans = np.array([[0.05 * t, -0.02, 0.5] for t in range(T)])
    seq = tmp_path / "seq.h5"
    write_mano_sequence(seq, pose, betas, trans)
    run_tool("gala-convert", "mano", seq, "-o", tmp_path / "out", "--synthetic-mano", "--seed", 11)
    ep = gala.Dataset(tmp_path / "out").episode("seq-0")
    hand = gala.Mano.synthetic("right")
    for t in range(T):
        c = hand.cloud(pose[t], betas[0], trans[t], seed=11, episode="seq-0")
        assert c["valid"]
        np.testing.assert_array_equal(c["points"], ep.points(t, "right"))
        np.testing.assert_array_equal(c["parts"], ep.parts(t, "right"))
        np.testing.assert_allclose(c["T_camera_wrist"], ep.wrist_pose(t, "right"), atol=1e-12)


def test_mano_mesh_and_cloud_agree():
    hand = gala.Mano.synthetic("right")
    pose = np.zeros(48)
    pose[3:] = 0.2
    trans = np.array([0.1, 0.0, 0.4])
    vertices, keypoints = hand.forward(pose, None, trans)
    assert vertices.shape == (hand.num_vertices, 3) and keypoints.shape == (21, 3)
    # a translation moves every vertex by itself
    moved, _ = hand.forward(pose, None, trans + [0, 0.1, 0])
    np.testing.assert_allclose(moved - vertices, np.tile([0, 0.1, 0], (hand.num_vertices, 1)), atol=1e-12)
    c = hand.cloud(pose, None, trans)
    # the cloud, mapped back to the camera frame, lies on the skinned mesh's triangles
    T = c["T_camera_wrist"]
    p = c["points"].astype(np.float64) @ T[:3, :3].T + T[:3, 3]
    tri = vertices[hand.faces]  # (F, 3, 3)
    lo, hi = tri.min(axis=1) - 1e-5, tri.max(axis=1) + 1e-5
    inside_box = ((p[:, None, :] >= lo[None]) & (p[:, None, :] <= hi[None])).all(axis=2)
    assert inside_box.any(axis=1).all()
    np.testing.assert_allclose(keypoints[0], T[:3, 3], atol=1e-9)  # the wrist frame's origin is the wrist keypoint
    with pytest.raises(gala.InvalidArgumentError):
        hand.forward(np.zeros(47))
    with pytest.raises(gala.InvalidArgumentError):
        hand.forward(pose, hand_mean="mean")


def test_a_missing_mano_model_names_the_file(tmp_path):
    with pytest.raises(gala.Error) as e:
        gala.Mano(tmp_path / "MANO_RIGHT.h5")
    assert isinstance(e.value, (gala.IoError, gala.NotFoundError))
    assert e.value.path == str(tmp_path / "MANO_RIGHT.h5")
    not_hdf5 = tmp_path / "model.h5"
    not_hdf5.write_bytes(b"not an HDF5 file")
    with pytest.raises(gala.Error) as e:
        gala.Mano(not_hdf5)
    assert e.value.path == str(not_hdf5)
