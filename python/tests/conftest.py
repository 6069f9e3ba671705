"""Fixtures of the gala Python tests: datasets written by gala's own tools (built in
build/bin, or GALA_BIN), in the layouts users feed in."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("GALA_BIN", ROOT / "build" / "bin"))


def run_tool(name, *args):
    """Runs a gala tool; returns its stdout (fails the test with its stderr)."""
    exe = BIN / name
    if not exe.exists():
        pytest.skip(f"{name} is not built in {BIN}: build the C++ tools first (scripts/setup.sh) or set GALA_BIN")
    r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"{name} {' '.join(map(str, args))} failed:\n{r.stderr}"
    return r.stdout


def make_example(path, *extra):
    run_tool("gala-make-example", path, "--grippers", 2, "--hands", 2, "--frames", 12, "--images", "--image-size",
             32, *extra)
    return path


@pytest.fixture(scope="session")
def example(tmp_path_factory):
    """The example dataset: 2 gripper + 2 two-hand episodes of 12 frames, with camera frames."""
    return make_example(tmp_path_factory.mktemp("example") / "ds")


@pytest.fixture(scope="session")
def example_f16(tmp_path_factory):
    """The same episodes with float16 points, uncompressed."""
    return make_example(tmp_path_factory.mktemp("example_f16") / "ds", "--points-dtype", "f16")


@pytest.fixture(scope="session")
def example_f16_zstd(tmp_path_factory):
    """The same episodes with float16 points and zstd blocks."""
    return make_example(tmp_path_factory.mktemp("example_f16_zstd") / "ds", "--points-dtype", "f16", "--codec",
                        "zstd")


def read_ply_points(path):
    """x, y, z and label of a binary PLY written by gala-inspect --export (PCL layout)."""
    import numpy as np

    data = pathlib.Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    count = int(next(line.split()[2] for line in header.splitlines() if line.startswith("element vertex")))
    names = [line.split()[2] for line in header.split("element vertex")[1].split("element")[0].splitlines()
             if line.startswith("property")]
    types = {"x": "<f4", "y": "<f4", "z": "<f4", "red": "u1", "green": "u1", "blue": "u1", "alpha": "u1",
             "label": "<u4"}
    dtype = np.dtype([(n, types[n]) for n in names])
    return np.frombuffer(data, dtype=dtype, count=count, offset=end)
