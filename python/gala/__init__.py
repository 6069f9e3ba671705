"""gala from Python: datasets of wrist-frame end-effector point clouds, embodiments, MANO.

Bindings over gala's C++ library (the same reader, sampler and clouds the tools use)::

    import gala
    ds = gala.Dataset("example-data")            # a folder, its manifest.json or one .gshard
    ep = ds.episode("hand-000")                   # or ds[0]; len(ds); for ep in ds: ...
    xyz = ep.points(0, "right")                   # (1024, 3) read-only view of the mapped shard
    ok = ep.valid("right")                        # (T,) bool

Arrays that come from a shard are read-only numpy views of the mapped file (no copy for
uncompressed shards; compressed arrays are decoded once per opened episode). Points stored
as float16 stay float16 unless ``decode_half_points=True`` or ``points(..., dtype=np.float32)``.
Errors raise the classes of :mod:`gala.errors`, with the C++ error's path, episode, frame,
side and field. ``gala.torch.PairDataset`` draws gala-train's start-goal pairs.
docs/python.md is the full reference.
"""

import json as _json
import os as _os

import numpy as _np

from . import _gala
from .errors import (DataLossError, Error, InternalError, InvalidArgumentError, IoError,  # noqa: F401
                     NotFoundError, UnsupportedError, UsageError)

__version__ = _gala.__version__
__all__ = ["Dataset", "Episode", "Embodiment", "Mano", "LatentCodes", "read_pairs", "SIDES", "Error",
           "InvalidArgumentError", "NotFoundError", "IoError", "DataLossError", "UnsupportedError"]

#: Side names, in the order of every (..., 2) array: left, then right.
SIDES = ("left", "right")
#: Code value of a start frame without a pair in a latent-code sidecar.
NO_CODE = _gala.NO_CODE


def _side_index(side):
    try:
        return SIDES.index(side)
    except ValueError:
        raise InvalidArgumentError(f"side '{side}' is not 'left' or 'right'", code="invalid_argument",
                                   field="side") from None


class Episode:
    """One episode of a dataset: its metadata and per-frame arrays (views of the shard)."""

    def __init__(self, native):
        self._e = native

    id = property(lambda self: self._e.id, doc="episode id, unique within its dataset")
    dataset = property(lambda self: self._e.dataset, doc='source dataset name, e.g. "droid"')
    embodiment = property(lambda self: self._e.embodiment, doc='embodiment name, e.g. "robotiq_2f85"')
    kind = property(lambda self: self._e.kind, doc='"human_hand", "dexterous_hand" or "gripper"')
    fps = property(lambda self: self._e.fps, doc="nominal frame rate, Hz")
    language = property(lambda self: self._e.language, doc="the instruction ('' when none)")
    source_path = property(lambda self: self._e.source_path, doc="the raw input it was converted from")
    pose_frame = property(lambda self: self._e.pose_frame, doc='frame of wrist_pose: "camera" or "world"')
    version = property(lambda self: self._e.version, doc="shard format version of the episode (1 or 2)")
    num_frames = property(lambda self: self._e.num_frames)
    num_points = property(lambda self: self._e.num_points, doc="points per cloud")
    points_half = property(lambda self: self._e.points_half, doc="points are stored as float16")
    part_names = property(lambda self: self._e.part_names, doc="name of each part id value")
    state_names = property(lambda self: self._e.state_names)
    action_names = property(lambda self: self._e.action_names)
    cameras = property(lambda self: self._e.cameras, doc="camera stream names")

    @property
    def timestamps(self):
        """(T,) float64 seconds."""
        return self._e.timestamps()

    @property
    def state(self):
        """(T, len(state_names)) float32 native state."""
        return self._e.state()

    @property
    def action(self):
        """(T, len(action_names)) float32 native action."""
        return self._e.action()

    @property
    def header(self):
        """The episode header as stored (docs/formats/shard.md), as a dict."""
        return _json.loads(self._e.header_json)

    @property
    def attributes(self):
        """Free-form source metadata from the header."""
        return self.header.get("attributes", {})

    def stores_side(self, side):
        """Whether the shard stores this side's clouds (a side never valid may be left out)."""
        return self._e.stores_side(side)

    def valid(self, side):
        """(T,) bool: the side's cloud is valid at each frame (a view)."""
        return self._e.valid()[:, _side_index(side)]

    def points(self, frame, side, dtype=None):
        """(N, 3) points of ``side`` at ``frame``: metres, the side's common frame
        (wrist-centred, palm-aligned; docs/frames.md). A read-only view of the shard
        (float16 for float16 episodes); ``dtype`` gives a converted copy instead. All zero
        where the side is invalid."""
        xyz = self._e.points(frame, side)
        return xyz if dtype is None or xyz.dtype == dtype else xyz.astype(dtype)

    def clouds(self, side, dtype=None):
        """(T, N, 3) every frame's points of ``side`` (a strided view)."""
        xyz = self._e.side_points(side)
        return xyz if dtype is None or xyz.dtype == dtype else xyz.astype(dtype)

    def parts(self, frame, side):
        """(N,) uint8 part id of each point (``part_names``)."""
        return self._e.parts(frame, side)

    def wrist_pose(self, frame, side):
        """(4, 4) float64 T_ref_wrist: the common frame's pose in ``pose_frame``, metres
        (all zero where the side is invalid)."""
        return self._e.wrist_pose(frame, side)

    def wrist_poses(self, side):
        """(T, 4, 4) float64 T_ref_wrist of every frame (a strided view)."""
        return self._e.side_wrist_poses(side)

    def image(self, camera, frame):
        """The camera frame decoded to (H, W, 3) uint8 RGB, or None where it has none."""
        return self._e.image(camera, frame)

    def image_bytes(self, camera, frame):
        """The camera frame as stored (JPEG bytes), or None."""
        return self._e.image_bytes(camera, frame)

    def camera_pose(self, camera, frame):
        """(4, 4) T_ref_camera (OpenCV camera axes), or None when the stream has no poses."""
        return self._e.camera_pose(camera, frame)

    def __repr__(self):
        return (f"gala.Episode(id={self.id!r}, embodiment={self.embodiment!r}, "
                f"num_frames={self.num_frames})")


class Dataset:
    """A gala dataset: ``path`` is a folder with manifest.json (or, without one, its
    .gshard files in name order), a manifest file, or one .gshard file.

    ``verify_checksums`` checks every block read (as gala's tools do); float16 points
    stay float16 unless ``decode_half_points``."""

    def __init__(self, path, *, verify_checksums=True, decode_half_points=False):
        self.path = _os.fspath(path)
        self._ds = _gala.Dataset(self.path, verify_checksums, decode_half_points)
        self._manifest = None

    def __len__(self):
        return len(self._ds)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        n = len(self)
        if not isinstance(i, (int, _np.integer)):
            raise TypeError(f"episode index must be an int or a slice, not {type(i).__name__}")
        if i < -n or i >= n:
            raise IndexError(f"episode index {i} out of range for a dataset of {n} episodes")
        return Episode(self._ds.episode(int(i) % n))

    def __iter__(self):
        for i in range(len(self)):
            yield Episode(self._ds.episode(i))

    def episode(self, episode_id):
        """The episode with this id; NotFoundError when the dataset has none."""
        i = self._ds.find(episode_id)
        if i < 0:
            raise NotFoundError(f"no episode '{episode_id}' in the dataset, {self.path}", code="not_found",
                                message=f"no episode '{episode_id}' in the dataset", path=self.path,
                                episode=episode_id)
        return Episode(self._ds.episode(i))

    @property
    def episode_ids(self):
        """Every episode id, in dataset order."""
        return [self._ds.episode_id(i) for i in range(len(self))]

    @property
    def shard_paths(self):
        return list(self._ds.shard_paths)

    @property
    def manifest(self):
        """manifest.json as a dict (docs/formats/manifest.md); None without a manifest."""
        if self._manifest is None:
            text = self._ds.manifest_json
            self._manifest = _json.loads(text) if text is not None else {}
        return self._manifest or None

    @property
    def statistics(self):
        """The manifest's dataset statistics (per embodiment; state/action per dimension)."""
        m = self.manifest
        return None if m is None else m.get("statistics")

    def __repr__(self):
        return f"gala.Dataset({self.path!r}, episodes={len(self)})"


class Embodiment:
    """An embodiment spec (embodiment.yaml or its folder) with its URDF/MJCF model.

    ``cloud(joints, side)`` gives the end-effector cloud gala-convert writes for those
    joint positions: (N, 3) float32 metres in the side's common frame and (N,) part ids.
    ``joints`` is a sequence in ``joint_names`` order or a dict name → value (radians or
    metres; joints not named stay at ``neutral``)."""

    def __init__(self, spec_path, *, model_dir="", points=0, cache=True):
        self._e = _gala.Embodiment(_os.fspath(spec_path), _os.fspath(model_dir), points, cache)

    name = property(lambda self: self._e.name)
    kind = property(lambda self: self._e.kind)
    num_points = property(lambda self: self._e.num_points)
    sides = property(lambda self: list(self._e.sides))
    joint_names = property(lambda self: list(self._e.joint_names), doc="independent movable joints")
    joint_limits = property(lambda self: self._e.joint_limits, doc="(J, 2) lower, upper; ±inf if unlimited")
    neutral = property(lambda self: self._e.neutral, doc="(J,) the rest pose (0 clamped into the limits)")
    required_sources = property(lambda self: list(self._e.required_sources), doc="log columns a joint log needs")

    def part_names(self, side):
        return list(self._e.part_names(side))

    def _joint_vector(self, joints):
        if isinstance(joints, dict):
            names = self.joint_names
            q = _np.array(self.neutral, dtype=_np.float64)
            for name, value in joints.items():
                if name not in names:
                    raise NotFoundError(f"embodiment '{self.name}' has no independent joint '{name}'",
                                        code="not_found", field=name)
                q[names.index(name)] = value
            return q
        return _np.ascontiguousarray(joints, dtype=_np.float64).reshape(-1)

    def cloud(self, joints, side, *, check_limits=True):
        """(points (N, 3) float32, part ids (N,) uint8) for these joint positions."""
        return self._e.cloud(self._joint_vector(joints), side, check_limits)

    def __repr__(self):
        return f"gala.Embodiment({self.name!r}, sides={self.sides})"


class Mano:
    """A MANO model file (gala's HDF5 layout, docs/formats/mano-model.md)."""

    def __init__(self, model_path):
        self._m = _gala.Mano(_os.fspath(model_path))

    @classmethod
    def synthetic(cls, side="right"):
        """gala's procedural hand model (not MANO; for demos and tests): the model
        ``gala-convert mano --synthetic-mano`` uses."""
        m = cls.__new__(cls)
        m._m = _gala.Mano.synthetic(side)
        return m

    side = property(lambda self: self._m.side)
    num_vertices = property(lambda self: self._m.num_vertices)
    faces = property(lambda self: self._m.faces, doc="(F, 3) int32 vertex indices")

    @staticmethod
    def _vec(x, n=None):
        """A float64 vector of `x`, or `n` zeros when `x` is None."""
        return _np.ascontiguousarray(_np.zeros(n) if x is None else x, dtype=_np.float64).reshape(-1)

    def forward(self, pose, betas=None, trans=None, *, hand_mean="flat"):
        """(vertices (V, 3), keypoints (21, 3) OpenPose order), metres, camera frame, from 48
        axis-angle pose values (global first), up to 10 betas and a translation (metres)."""
        return self._m.forward(self._vec(pose), self._vec(betas, 10), self._vec(trans, 3), hand_mean)

    def cloud(self, pose, betas=None, trans=None, *, hand_mean="flat", seed=1, episode="", num_points=1024):
        """The hand cloud gala-convert writes for these parameters: a dict with ``points``
        (N, 3) float32 in the wrist frame, ``parts``, ``T_camera_wrist`` (4, 4),
        ``keypoints_camera`` (21, 3), ``action`` and ``valid``. The surface samples are
        drawn from (seed, episode), as the converter draws them per episode."""
        return self._m.cloud(self._vec(pose), self._vec(betas, 10), self._vec(trans, 3), hand_mean, seed,
                             episode, num_points)


class LatentCodes:
    """A latent-code sidecar (gala-encode; docs/formats/latent-codes.md): per episode and
    start frame the ``codes_per_frame`` codes of the pair (s, s + horizon), NO_CODE where
    a start has no pair."""

    def __init__(self, path):
        d = _gala.read_latent_codes(_os.fspath(path))
        self.codes = d["codes"]  # (rows, codes_per_frame) int32
        self.codes_per_frame = d["codes_per_frame"]
        self.codebook_size = d["codebook_size"]
        self.horizon = d["horizon"]
        self.episode_ids = list(d["episode_ids"])
        self.description = _json.loads(d["description_json"])
        self._rows = {eid: (int(row), int(frames)) for eid, row, frames
                      in zip(self.episode_ids, d["episode_row"], d["episode_frames"])}

    def __len__(self):
        return len(self.episode_ids)

    def __contains__(self, episode_id):
        return episode_id in self._rows

    def __getitem__(self, episode_id):
        """(frames, codes_per_frame) int32 codes of one episode (a view)."""
        try:
            row, frames = self._rows[episode_id]
        except KeyError:
            raise NotFoundError(f"no episode '{episode_id}' in the latent codes", code="not_found",
                                episode=episode_id) from None
        return self.codes[row:row + frames]

    def at(self, episode_id, start_frame):
        """The codes of (episode, start frame)."""
        return self[episode_id][start_frame]


def read_pairs(path):
    """A fixed pair set written by gala-pairs (docs/formats/pairs.md) as a dict of arrays:
    the keys of a PairDataset batch (``start``, ``goal`` (P, 2, N, 3), ``valid``, ...) plus
    ``episode_ids`` and ``description``."""
    d = _gala.read_pair_file(_os.fspath(path))
    d["episode_ids"] = list(d["episode_ids"])
    d["description"] = _json.loads(d.pop("description_json"))
    return d
