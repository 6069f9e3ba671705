"""gala-train's start-goal pairs as a PyTorch IterableDataset.

    from gala.torch import PairDataset
    pairs = PairDataset("example-data", "train.yaml")        # or a dict of gala-train keys
    loader = torch.utils.data.DataLoader(pairs, batch_size=None, num_workers=2)
    for batch in loader:                                      # batch k = gala-train's step k
        batch["start"], batch["goal"]                         # (B, 2, N, 3) float32, left then right

Each item is one whole batch (use ``batch_size=None`` in the DataLoader): global batch b
holds pairs [b·B, (b+1)·B) of the sampler's stream, exactly the pairs gala-train draws at
step b for the same configuration (seed, data section, train.batch_size). Batches are
split across DataLoader workers and distributed ranks by index, so what a rank sees does
not depend on the number of workers: rank r of R gets batches first_batch + r, + r + R, ...
in order.
"""

import json as _json
import os as _os

import numpy as _np
import torch as _torch

from . import Dataset, _gala


def _config_document(config):
    if config is None:
        return "", {}
    if isinstance(config, (str, _os.PathLike)):
        return _os.fspath(config), {}
    if isinstance(config, dict):
        return "", _json.loads(_json.dumps(config))  # a deep copy: the caller's dict is not changed
    raise TypeError(f"config must be a path to a gala-train configuration or a dict, not {type(config).__name__}")


def _merge(doc, patch):
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            _merge(doc[key], value)
        else:
            doc[key] = value
    return doc


class PairBatch(dict):
    """One batch: a dict of tensors (the keys of PairDataset). Pickled, e.g. through a
    DataLoader worker's queue, it travels as one buffer: torch moves every tensor through
    its own shared-memory segment, and a dozen small tensors cost more than the batch."""

    def __reduce__(self):
        layout, others, offset = [], {}, 0
        for key, value in self.items():
            if isinstance(value, _torch.Tensor):
                offset = (offset + 7) // 8 * 8  # every dtype's alignment
                nbytes = value.numel() * value.element_size()
                layout.append((key, value.dtype, tuple(value.shape), offset, nbytes))
                offset += nbytes
            else:
                others[key] = value
        buffer = _torch.empty(offset, dtype=_torch.uint8)
        for key, _, _, start, nbytes in layout:
            buffer[start:start + nbytes] = self[key].contiguous().reshape(-1).view(_torch.uint8)
        return _unpack_batch, (buffer, layout, others)


def _unpack_batch(buffer, layout, others):
    batch = PairBatch(others)
    for key, dtype, shape, start, nbytes in layout:
        batch[key] = buffer[start:start + nbytes].view(dtype).reshape(shape)  # views of the one buffer
    return batch


def _tensor(array):
    if array.dtype == _np.uint64:  # torch has no uint64: the same bits as int64
        array = array.view(_np.int64)
    return _torch.from_numpy(array)


class PairDataset(_torch.utils.data.IterableDataset):
    """Start-goal pair batches of a gala dataset.

    ``dataset``: a :class:`gala.Dataset` or its path. ``config``: a gala-train YAML file
    (read as gala-train reads it), a dict of gala-train keys (``seed``, ``data``,
    ``train``, ``model``: docs/tools/gala-train.md), or None for gala-train's defaults;
    ``overrides`` is merged into it (e.g. ``{"data": {"num_points": 1024}}``). The
    configuration's data source (data.dataset, a data.datasets mixture or
    data.fixed_pairs) is replaced by ``dataset``. ``batch_size`` defaults to
    train.batch_size and ``num_batches`` to train.steps − first_batch (the batches of one
    gala-train run); ``rank`` and ``world_size`` default to torch.distributed's when it is
    initialised, else 0 and 1. ``threads``: C++ threads that assemble batches ahead of
    the iteration in each iterating process (gala's PairLoader, GIL released); with
    ``num_workers=0`` they are the fast path (docs/python.md, "Speed"). ``prefetch``:
    batches they keep ready or in flight.

    A batch is a dict of tensors: ``start``, ``goal`` (B, 2, N, 3) float32 (normalised
    and augmented; side 0 left, 1 right; zero where invalid), ``valid`` and
    ``duplicated`` (B, 2) bool, ``episode`` (B,) int64 dataset ordinal, ``start_frame``,
    ``goal_frame`` (B,) int32, ``reversed`` (B,) bool, ``normalization`` and
    ``augmentation`` (B, 2, 4, 4) float64 Sim(3) matrices, ``language_hash`` (B,) int64
    (the bits of XXH64), ``batch_index``; with a camera also ``start_image``,
    ``goal_image`` (B, S, S, 3) uint8 and ``image_valid`` (B,) bool.
    """

    def __init__(self, dataset, config=None, *, overrides=None, batch_size=None, num_batches=None, first_batch=0,
                 rank=None, world_size=None, threads=1, prefetch=4):
        super().__init__()
        self.dataset_path = dataset.path if isinstance(dataset, Dataset) else _os.fspath(dataset)
        path, doc = _config_document(config)
        patch = _merge({}, overrides or {})
        if batch_size is not None:
            _merge(patch, {"train": {"batch_size": int(batch_size)}})
        # ``dataset`` is the one data source: a mixture (data.datasets) or pair file of the
        # configuration is dropped (None is a merge patch's removal)
        _merge(patch, {"data": {"dataset": _os.path.abspath(self.dataset_path), "datasets": None,
                                "fixed_pairs": None}})
        if path:
            self._config_path, self._config_json = path, _json.dumps(patch)
        else:
            doc = _merge(doc, patch)
            for key in ("datasets", "fixed_pairs"):
                doc["data"].pop(key)
            self._config_path, self._config_json = "", _json.dumps(doc)
        if rank is None or world_size is None:
            dist = _torch.distributed
            if dist.is_available() and dist.is_initialized():
                rank, world_size = dist.get_rank(), dist.get_world_size()
            else:
                rank, world_size = 0, 1
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} is not in [0, world_size {world_size})")
        self.rank, self.world_size = int(rank), int(world_size)
        self.first_batch = int(first_batch)
        if threads < 1 or prefetch < 1:
            raise ValueError(f"threads ({threads}) and prefetch ({prefetch}) must be at least 1")
        self.threads, self.prefetch = int(threads), int(prefetch)
        self._pid = None
        self._sampler = None
        s = self.sampler  # checks the configuration and the dataset now, in the caller's process
        self.batch_size = s.batch_size
        total = s.steps - self.first_batch if num_batches is None else int(num_batches)
        self.num_batches = max(0, total)

    @property
    def sampler(self):
        """The C++ pair sampler (one per process: DataLoader workers open their own)."""
        if self._sampler is None or self._pid != _os.getpid():
            ds = _gala.Dataset(self.dataset_path, True, False)
            self._sampler = _gala.PairSampler(ds, self._config_path, self._config_json)
            self._pid = _os.getpid()
        return self._sampler

    @property
    def pairs_per_epoch(self):
        return self.sampler.pairs_per_epoch

    @property
    def num_points(self):
        return self.sampler.num_points

    def batch_indices(self, worker=0, num_workers=1):
        """Global batch indices that this rank's ``worker`` of ``num_workers`` yields, in order."""
        mine = range(self.first_batch + self.rank, self.first_batch + self.num_batches, self.world_size)
        return mine[worker::num_workers]

    def batch(self, index):
        """Global batch ``index`` as a dict of tensors (what gala-train's step ``index`` trains on)."""
        d = self.sampler.batch(index * self.batch_size, self.batch_size)
        out = PairBatch((k, _tensor(v)) for k, v in d.items())
        out["batch_index"] = int(index)
        return out

    def __len__(self):
        return len(self.batch_indices())

    def __iter__(self):
        info = _torch.utils.data.get_worker_info()
        worker, workers = (0, 1) if info is None else (info.id, info.num_workers)
        indices = self.batch_indices(worker, workers)
        if not indices:
            return
        loader = _gala.PairLoader(self.sampler, self.batch_size, indices.start, indices.step, self.threads,
                                  self.prefetch)
        for b in indices:
            out = PairBatch((k, _tensor(v)) for k, v in loader.next().items())
            out["batch_index"] = b
            yield out

    def __getstate__(self):  # for spawned workers: the C++ sampler is reopened there
        state = dict(self.__dict__)
        state["_sampler"] = None
        state["_pid"] = None
        return state
