"""gala.Dataset and gala.Episode against gala's tools (gala-inspect) and the geometry."""

import json
import pathlib

import numpy as np
import pytest

import gala
from conftest import read_ply_points, run_tool


def test_episodes_and_metadata_are_those_gala_inspect_reports(example):
    ds = gala.Dataset(example)
    summary = json.loads(run_tool("gala-inspect", example, "--json"))
    assert len(ds) == summary["episodes"] == 4
    assert sum(ep.num_frames for ep in ds) == summary["frames"]
    assert ds.episode_ids == ["gripper-000", "gripper-001", "hand-000", "hand-001"]
    for i, ep in enumerate(ds):
        info = json.loads(run_tool("gala-inspect", example, "--episode", ep.id, "--json"))
        assert ds[i].id == ep.id == info["episode_id"]
        assert ep.embodiment == info["embodiment"]
        assert ep.kind == info["embodiment_kind"]
        assert ep.num_frames == info["num_frames"] == 12
        assert ep.fps == pytest.approx(info["fps"])
        assert ep.action_names == info["action_names"]
        assert ep.state.shape == (12, len(ep.state_names))
        assert ep.action.shape == (12, len(ep.action_names))
    assert ds[-1].id == "hand-001"
    assert [e.id for e in ds[1:3]] == ["gripper-001", "hand-000"]
    with pytest.raises(IndexError):
        ds[4]


def test_manifest_and_statistics_are_dicts_of_the_manifest_file(example):
    ds = gala.Dataset(example / "manifest.json")
    on_disk = json.loads((example / "manifest.json").read_text())
    assert [e["id"] for e in ds.manifest["episodes"]] == [e["id"] for e in on_disk["episodes"]]
    assert ds.manifest["created_by"] == "gala-make-example"
    assert set(ds.statistics) == set(on_disk["statistics"])
    # without a manifest (one shard): no manifest, the same episodes
    shard = gala.Dataset(example / "shard-00000.gshard")
    assert shard.manifest is None and shard.statistics is None
    assert shard.episode_ids == ds.episode_ids


@pytest.mark.parametrize("side", ["left", "right"])
def test_points_and_parts_equal_gala_inspect_export(example, tmp_path, side):
    ep = gala.Dataset(example).episode("hand-000")
    for frame in (0, 7):
        if not ep.valid(side)[frame]:
            continue
        ply = tmp_path / f"{side}-{frame}.ply"
        run_tool("gala-inspect", example, "--episode", "hand-000", "--frame", frame, "--side", side, "--export", ply)
        exported = read_ply_points(ply)
        xyz = ep.points(frame, side)
        assert xyz.shape == (1024, 3) and xyz.dtype == np.float32
        np.testing.assert_array_equal(xyz[:, 0], exported["x"])
        np.testing.assert_array_equal(xyz[:, 2], exported["z"])
        # label = part id + 256 × side (docs/tools/gala-inspect.md)
        np.testing.assert_array_equal(ep.parts(frame, side).astype(np.uint32) + 256 * gala.SIDES.index(side),
                                      exported["label"])


def test_arrays_are_read_only_views_of_the_mapped_shard(example):
    ep = gala.Dataset(example).episode("hand-000")
    a = ep.points(3, "right")
    b = ep.points(3, "right")
    assert np.shares_memory(a, b)  # two accesses, one memory: no copy per access
    assert not a.flags.writeable
    with pytest.raises(ValueError):
        a[0, 0] = 1
    clouds = ep.clouds("right")
    assert clouds.shape == (12, 1024, 3)
    assert np.shares_memory(clouds, a)
    np.testing.assert_array_equal(clouds[3], a)
    assert np.shares_memory(ep.wrist_poses("right")[3], ep.wrist_pose(3, "right"))
    assert np.shares_memory(ep.valid("left"), ep.valid("left"))
    # the views keep the mapping alive after the dataset and episode objects are gone
    del ep
    assert np.isfinite(a).all() and np.abs(a).max() > 0


def test_validity_and_wrist_poses(example):
    ep = gala.Dataset(example).episode("hand-000")
    info = json.loads(run_tool("gala-inspect", example, "--episode", "hand-000", "--json"))
    for side in gala.SIDES:
        valid = ep.valid(side)
        assert valid.dtype == np.bool_ and valid.shape == (12,)
        assert int(valid.sum()) == info["valid_frames"][side]
        for f in range(12):
            T = ep.wrist_pose(f, side)
            if valid[f]:
                R = T[:3, :3]
                np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
                assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-9)
                np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
            else:  # invalid: all zero, and so are the points
                assert not T.any() and not ep.points(f, side).any()
    assert (np.diff(ep.timestamps) > 0).all()


def test_camera_frames_decode_to_rgb(example):
    ep = gala.Dataset(example).episode("hand-000")
    assert ep.cameras == ["synthetic_cam"]
    camera = ep.header["cameras"][0]
    image = ep.image("synthetic_cam", 0)
    assert image.shape == (camera["height"], camera["width"], 3) and image.dtype == np.uint8
    assert image.std() > 0  # a rendered picture, not a blank one
    assert ep.image_bytes("synthetic_cam", 0)[:2] == b"\xff\xd8"  # JPEG as stored
    with pytest.raises(gala.InvalidArgumentError):
        ep.image("synthetic_cam", 12)


def test_float16_points_stay_float16_and_match_the_float32_dataset(example, example_f16, example_f16_zstd):
    f32 = gala.Dataset(example).episode("hand-000")
    for path in (example_f16, example_f16_zstd):
        ep = gala.Dataset(path).episode("hand-000")
        assert ep.points_half
        half = ep.points(2, "right")
        assert half.dtype == np.float16 and half.shape == (1024, 3)
        assert np.shares_memory(half, ep.points(2, "right"))
        ref = f32.points(2, "right")
        # the float16 value nearest the float32 one
        np.testing.assert_array_equal(half, ref.astype(np.float16))
        as_f32 = ep.points(2, "right", dtype=np.float32)
        assert as_f32.dtype == np.float32
        np.testing.assert_array_equal(as_f32, half.astype(np.float32))
        assert ep.clouds("left").dtype == np.float16
        decoded = gala.Dataset(path, decode_half_points=True).episode("hand-000")
        assert not decoded.points(2, "right").dtype == np.float16
        np.testing.assert_array_equal(decoded.points(2, "right"), as_f32)


V1 = pathlib.Path(__file__).resolve().parents[2] / "tests" / "fixtures" / "shard-v1"


@pytest.mark.parametrize("name", ["raw-f32-images.gshard", "zstd-f16.gshard"])
def test_version1_shards_with_interleaved_sides_read_as_gala_inspect_exports_them(tmp_path, name):
    ds = gala.Dataset(V1 / name)
    for ep in ds:
        assert ep.version == 1
        for side in gala.SIDES:
            clouds = ep.clouds(side)  # strided over the interleaved (frame, side) clouds
            for f in range(ep.num_frames):
                np.testing.assert_array_equal(clouds[f], ep.points(f, side))
                np.testing.assert_array_equal(ep.wrist_poses(side)[f], ep.wrist_pose(f, side))
            f = int(np.flatnonzero(ep.valid(side))[-1]) if ep.valid(side).any() else None
            if f is None:
                continue
            ply = tmp_path / f"{ep.id}-{side}.ply"
            run_tool("gala-inspect", V1 / name, "--episode", ep.id, "--frame", f, "--side", side, "--export", ply)
            exported = read_ply_points(ply)
            np.testing.assert_array_equal(ep.points(f, side, dtype=np.float32)[:, 1], exported["y"])
