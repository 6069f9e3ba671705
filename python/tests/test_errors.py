"""Errors raise gala's exception classes with the C++ error's context."""

import shutil
import subprocess

import numpy as np
import pytest

import gala
from conftest import BIN, ROOT, run_tool


def test_a_missing_dataset_is_not_found_naming_the_path(tmp_path):
    with pytest.raises(gala.NotFoundError) as e:
        gala.Dataset(tmp_path / "nowhere")
    assert isinstance(e.value, LookupError) and e.value.code == "not_found"
    assert str(tmp_path / "nowhere") in e.value.path
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(gala.NotFoundError, match="neither manifest.json nor .gshard"):
        gala.Dataset(empty)


def test_a_truncated_shard_is_data_loss_naming_the_trailer(example, tmp_path):
    shard = tmp_path / "cut.gshard"
    data = (example / "shard-00000.gshard").read_bytes()
    shard.write_bytes(data[: len(data) // 2])
    with pytest.raises(gala.DataLossError) as e:
        gala.Dataset(shard)
    assert e.value.path == str(shard)
    assert e.value.field.startswith("trailer")
    assert str(e.value).startswith(e.value.message) and str(shard) in str(e.value)


def test_a_flipped_byte_names_the_episode_and_array_as_gala_check_does(example, tmp_path):
    damaged = tmp_path / "ds"
    shutil.copytree(example, damaged)
    shard = damaged / "shard-00000.gshard"
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0x40  # inside some episode's clouds
    shard.write_bytes(bytes(data))
    ds = gala.Dataset(shard)  # the index and trailer are intact
    failures = []
    for i in range(len(ds)):
        try:
            ds[i]
        except gala.DataLossError as e:
            failures.append(e)
    assert len(failures) == 1
    e = failures[0]
    assert e.episode in ds.episode_ids and e.field.startswith("arrays/")
    check = subprocess.run([str(BIN / "gala-check"), str(shard)], capture_output=True, text=True)
    assert check.returncode == 1
    assert e.episode in check.stdout + check.stderr and e.field in check.stdout + check.stderr
    # without checksum verification the episode opens (the damage is in its payload)
    unchecked = gala.Dataset(shard, verify_checksums=False)
    assert unchecked.episode(e.episode).num_frames == 12


def test_bad_requests_are_invalid_arguments_with_their_context(example):
    ds = gala.Dataset(example)
    ep = ds.episode("hand-000")
    with pytest.raises(gala.InvalidArgumentError) as e:
        ep.points(12, "right")
    assert (e.value.episode, e.value.frame) == ("hand-000", 12)
    assert isinstance(e.value, ValueError)
    with pytest.raises(gala.InvalidArgumentError, match="side"):
        ep.points(0, "middle")
    with pytest.raises(gala.InvalidArgumentError):
        ep.valid("both")
    with pytest.raises(gala.NotFoundError) as e:
        ds.episode("no-such-episode")
    assert e.value.episode == "no-such-episode"
    with pytest.raises(gala.NotFoundError):
        ep.image("no_such_camera", 0)


def test_latent_codes_read_with_no_code_past_the_horizon_and_damage_is_caught(example, tmp_path):
    if not (BIN / "gala-train").exists():
        pytest.skip(f"gala-train is not built in {BIN} (the trainer needs libtorch and GCC)")
    run_tool("gala-train", ROOT / "examples" / "train_tiny.yaml", "--dataset", example, "--output", tmp_path / "run",
             "--steps", 2, "--quiet")
    codes_path = tmp_path / "codes.glc"
    run_tool("gala-encode", tmp_path / "run" / "checkpoints" / "final.pt", example, "--horizon", 4, "-o", codes_path,
             "--quiet")
    codes = gala.LatentCodes(codes_path)
    ds = gala.Dataset(example)
    assert codes.episode_ids == ds.episode_ids and codes.horizon == 4
    assert codes.codebook_size == 32
    for ep in ds:
        c = codes[ep.id]
        assert c.shape == (ep.num_frames, codes.codes_per_frame)
        assert (c[ep.num_frames - 4:] == gala.NO_CODE).all()  # no goal 4 frames on
        has_pair = np.array([ep.valid(side)[:-4] & ep.valid(side)[4:] for side in gala.SIDES]).any(axis=0)
        assert ((c[:-4] >= 0).all(axis=1) == has_pair).all()
        assert (c[c >= 0] < codes.codebook_size).all()
        assert np.shares_memory(codes.at(ep.id, 0), c)
    data = bytearray(codes_path.read_bytes())
    data[-5] ^= 1
    codes_path.write_bytes(bytes(data))
    with pytest.raises(gala.DataLossError) as e:
        gala.LatentCodes(codes_path)
    assert e.value.path == str(codes_path)


def test_a_folder_named_like_a_shard_is_an_io_error(tmp_path):
    (tmp_path / "ds" / "part.gshard").mkdir(parents=True)
    with pytest.raises(gala.IoError, match="is a folder") as e:
        gala.Dataset(tmp_path / "ds")
    assert isinstance(e.value, OSError) and e.value.path == str(tmp_path / "ds" / "part.gshard")
