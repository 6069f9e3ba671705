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
import math as _math
import mmap as _mmap
import multiprocessing.util as _mp_util
import os as _os
import weakref as _weakref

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


def _dataset_path(d):
    """The absolute path of a dataset given as a gala.Dataset or a path."""
    return _os.path.abspath(d.path if isinstance(d, Dataset) else _os.fspath(d))


def _mixture_entries(entries):
    """``data.datasets`` entries from PairDataset's list form (paths absolute)."""
    out = []
    for i, e in enumerate(entries):
        if isinstance(e, dict):
            if "path" not in e:
                raise ValueError(f"mixture entry {i} has no 'path'")
            entry = dict(e)
        elif isinstance(e, tuple):
            if len(e) != 2:
                raise ValueError(f"mixture entry {i} is a tuple of {len(e)} values, not (path, weight)")
            entry = {"path": e[0], "weight": float(e[1])}
        else:
            entry = {"path": e}
        entry["path"] = _dataset_path(entry["path"])
        out.append(entry)
    if not out:
        raise ValueError("a mixture needs at least one dataset")
    return out


def _merge(doc, patch):
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            _merge(doc[key], value)
        else:
            doc[key] = value
    return doc


class PairBatch(dict):
    """One batch: a dict of tensors (the keys of PairDataset). Pickled, e.g. through a
    DataLoader worker's queue, a batch that a worker assembled in one of its shared-memory
    slots (_SlotRing) travels as the slot's number; any other batch as one buffer (torch
    moves every tensor through its own shared-memory segment, and a dozen small tensors
    cost more than the batch)."""

    def __copy__(self):  # torch 2's default_convert copies batches: no trip through __reduce__
        return PairBatch(self)

    def __reduce__(self):
        for ring in _worker_rings.values():
            k, message = ring.locate(self)
            if message is not None:
                return _unpack_slot, message
            if k is not None:
                # a slot's batch that code in the worker changed (a tensor added or
                # replaced): it travels packed, and the packed copy no longer needs the slot
                reduced = self._packed()
                ring.release(k)
                return reduced
        return self._packed()

    def _packed(self):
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


# A DataLoader worker's batches cross to the training process through a ring of slots in
# one shared-memory file (/dev/shm) that both processes map once: the worker writes batch
# k into a free slot and sends only the slot's number and layout; the training process
# builds the batch's tensors as views of the slot and marks the slot free again when the
# last of them is gone (a finalizer on the slot's array, which every view keeps alive).
# Without a free slot (the consumer holds every slot's batch), without /dev/shm or without
# the space, a batch takes the one-buffer path above. The file is unlinked as soon as the
# training process has mapped it, or when the worker exits.
_SHM_DIR = "/dev/shm"
_RING_MAGIC = 0x474C5231  # "GLR1"
_RING_BYTES = 256 << 20   # at most this much shared memory per worker
_RING_SLOTS = 8
_worker_rings = {}        # this process's rings, by id of the dataset (workers)
_mapped_rings = {}        # rings mapped from workers, by path (training process)


_NUMPY_DTYPE = {_torch.float32: "<f4", _torch.float64: "<f8", _torch.float16: "<f2", _torch.int64: "<i8",
                _torch.int32: "<i4", _torch.int16: "<i2", _torch.uint8: "|u1", _torch.int8: "|i1", _torch.bool: "|b1"}


def _align(n, a):
    return (n + a - 1) // a * a


class _SlotRing:
    """The slots of one worker process, or of one worker mapped in the training process.

    Layout of the file: int32 magic, int32 slot count, int64 slot bytes, int32 flag per slot
    from byte 64 (1 while a batch in the slot may be read), then the slots from
    ``header`` = 64 + the flags rounded up to 64 bytes."""

    def __init__(self, path, mm):
        self.path, self.mm = path, mm
        head = _np.frombuffer(mm, dtype=_np.int32, count=2)
        if int(head[0]) != _RING_MAGIC:
            raise RuntimeError(f"{path}: not a gala batch ring")
        self.count = int(head[1])
        self.slot = int(_np.frombuffer(mm, dtype=_np.int64, count=1, offset=8)[0])
        self.flags = _np.frombuffer(mm, dtype=_np.int32, count=self.count, offset=64)
        self.header = 64 + _align(4 * self.count, 64)
        self.next = 0
        self.views = {}  # slot → (layout signature, [(key, numpy view, tensor)])

    @staticmethod
    def create(slot_bytes):
        """A new ring in /dev/shm for slots of ``slot_bytes``, or None where it cannot be made."""
        slot = _align(slot_bytes, 64)
        count = max(2, min(_RING_SLOTS, _RING_BYTES // max(slot, 1)))
        header = 64 + _align(4 * count, 64)
        total = header + count * slot
        try:
            st = _os.statvfs(_SHM_DIR)
            if st.f_bavail * st.f_frsize < 2 * total:
                return None
            path = _os.path.join(_SHM_DIR, f"gala-batches-{_os.getpid()}-{_os.urandom(6).hex()}")
            fd = _os.open(path, _os.O_RDWR | _os.O_CREAT | _os.O_EXCL, 0o600)
        except OSError:
            return None
        try:
            _os.posix_fallocate(fd, 0, total)  # the pages exist now: no SIGBUS on a full /dev/shm later
            mm = _mmap.mmap(fd, total)
        except OSError:
            _os.unlink(path)
            return None
        finally:
            _os.close(fd)
        _np.frombuffer(mm, dtype=_np.int32, count=2)[:] = (_RING_MAGIC, count)
        _np.frombuffer(mm, dtype=_np.int64, count=1, offset=8)[0] = slot
        ring = _SlotRing(path, mm)
        ring.owner = _os.getpid()
        _mp_util.Finalize(ring, _unlink_quietly, args=(path,), exitpriority=10)
        return ring

    def fill(self, arrays):
        """The C++ loader's arrays copied into a free slot, as a PairBatch of views; None
        when no slot is free or the batch does not fit."""
        layout, offset = [], 0
        for key, a in arrays.items():
            if a.dtype == _np.uint64:  # torch has no uint64: the same bits as int64
                a = a.view(_np.int64)
            offset = _align(offset, 8)  # every dtype's alignment
            layout.append((key, a, offset))
            offset += a.nbytes
        if offset > self.slot:
            return None
        for step in range(self.count):
            k = (self.next + step) % self.count
            if self.flags[k] == 0:
                break
        else:
            return None
        self.next = (k + 1) % self.count
        self.flags[k] = 1
        # the views of a slot are made once per layout: the slot's previous batch is gone
        # when its flag is 0, so its tensors can be handed out again
        signature = tuple((key, a.dtype.str, a.shape) for key, a, _ in layout)
        views = self.views.get(k)
        if views is None or views[0] != signature:
            base = self.header + k * self.slot
            made = []
            for key, a, start in layout:
                view = _np.frombuffer(self.mm, dtype=a.dtype, count=a.size, offset=base + start).reshape(a.shape)
                made.append((key, view, _torch.from_numpy(view)))
            views = self.views[k] = (signature, made)
        out = PairBatch()
        for (key, view, tensor), (_, a, _) in zip(views[1], layout):
            view[...] = a
            out[key] = tensor
        return out

    def locate(self, batch):
        """(slot, message): the slot of this ring that holds a tensor of ``batch`` (None if
        none does), and (path, slot, layout, others) when every tensor lies in that one slot
        (else None)."""
        if getattr(self, "owner", None) != _os.getpid():
            return None, None
        origin = _np.frombuffer(self.mm, dtype=_np.uint8, count=1).ctypes.data
        layout, others, k, whole = [], {}, None, True
        for key, value in batch.items():
            if not isinstance(value, _torch.Tensor):
                others[key] = value
                continue
            start = value.data_ptr() - origin - self.header
            end = start + value.numel() * value.element_size()
            slot = start // self.slot if start >= 0 else -1
            inside = value.device.type == "cpu" and 0 <= slot < self.count and end <= (slot + 1) * self.slot
            if inside and k is None:
                k = slot
            if not (inside and slot == k and value.is_contiguous() and value.dtype in _NUMPY_DTYPE):
                whole = False
                continue
            layout.append((key, _NUMPY_DTYPE[value.dtype], tuple(value.shape), start - slot * self.slot))
        if k is None or not whole:
            return k, None
        return k, (self.path, k, layout, others)

    def release(self, k):
        self.flags[k] = 0


class _NoRing:
    """Stands for a ring that could not be made (no /dev/shm, or no space there)."""

    def fill(self, arrays):
        return None

    def locate(self, batch):
        return None, None


def _unlink_quietly(path):
    try:
        _os.unlink(path)
    except OSError:
        pass


def _mapped_ring(path):
    ring = _mapped_rings.get(path)
    if ring is None:
        # rings of workers that have exited go: their batches keep what they map alive
        for p in [p for p in _mapped_rings if not _pid_alive(int(_os.path.basename(p).split("-")[2]))]:
            del _mapped_rings[p]
        fd = _os.open(path, _os.O_RDWR)
        try:
            mm = _mmap.mmap(fd, 0)
        finally:
            _os.close(fd)
        _unlink_quietly(path)  # both processes have it mapped: nothing is left behind in /dev/shm
        ring = _mapped_rings[path] = _SlotRing(path, mm)
    return ring


def _pid_alive(pid):
    try:
        _os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        pass
    return True


def _unpack_slot(path, k, layout, others):
    ring = _mapped_ring(path)
    base = _np.frombuffer(ring.mm, dtype=_np.uint8, count=ring.slot, offset=ring.header + k * ring.slot)
    _weakref.finalize(base, ring.release, k)  # every view below keeps `base` alive
    batch = PairBatch(others)
    for key, dtype, shape, start in layout:
        dt = _np.dtype(dtype)
        n = _math.prod(shape) * dt.itemsize
        batch[key] = _torch.from_numpy(base[start:start + n].view(dt).reshape(shape))
    return batch


def _tensor(array):
    if array.dtype == _np.uint64:  # torch has no uint64: the same bits as int64
        array = array.view(_np.int64)
    return _torch.from_numpy(array)


class PairDataset(_torch.utils.data.IterableDataset):
    """Start-goal pair batches of a gala dataset.

    ``dataset``: a :class:`gala.Dataset` or its path; a list for a mixture as gala-train's
    ``data.datasets``, each entry a path, a :class:`gala.Dataset`, a ``(path, weight)``
    tuple or a dict with ``path`` and optionally ``weight``, ``interval`` and ``name``; or
    None for the configuration's own data source (``data.dataset`` or ``data.datasets``).
    ``config``: a gala-train YAML file (read as gala-train reads it), a dict of gala-train
    keys (``seed``, ``data``, ``train``, ``model``: docs/tools/gala-train.md), or None for
    gala-train's defaults; ``overrides`` is merged into it (e.g. ``{"data":
    {"num_points": 1024}}``). A ``dataset`` given replaces the configuration's data source
    (data.dataset, a data.datasets mixture or data.fixed_pairs). ``batch_size`` defaults to
    train.batch_size and ``num_batches`` to train.steps − first_batch (the batches of one
    gala-train run); ``rank`` and ``world_size`` default to torch.distributed's when it is
    initialised, else 0 and 1. ``threads``: C++ threads that assemble batches ahead of
    the iteration in each iterating process (gala's PairLoader, GIL released); with
    ``num_workers=0`` they are the fast path (docs/python.md, "Speed"). ``prefetch``:
    batches they keep ready or in flight. ``shared_slots``: DataLoader workers hand batches
    to the training process through slots of a shared-memory file that both map once
    (docs/python.md, "Speed"); False sends every batch through torch's own queue path.

    A batch is a dict of tensors: ``start``, ``goal`` (B, 2, N, 3) float32 (normalised
    and augmented; side 0 left, 1 right; zero where invalid), ``valid`` and
    ``duplicated`` (B, 2) bool, ``episode`` (B,) int64 sampler ordinal (the dataset
    ordinal; in a mixture the entries' episodes counted in order), ``dataset`` (B,) int32
    the mixture entry (0 with one dataset), ``start_frame``,
    ``goal_frame`` (B,) int32, ``reversed`` (B,) bool, ``normalization`` and
    ``augmentation`` (B, 2, 4, 4) float64 Sim(3) matrices, ``language_hash`` (B,) int64
    (the bits of XXH64), ``batch_index``; with a camera also ``start_image``,
    ``goal_image`` (B, S, S, 3) uint8 and ``image_valid`` (B,) bool.
    """

    def __init__(self, dataset, config=None, *, overrides=None, batch_size=None, num_batches=None, first_batch=0,
                 rank=None, world_size=None, threads=1, prefetch=4, shared_slots=True):
        super().__init__()
        path, doc = _config_document(config)
        patch = _merge({}, overrides or {})
        if batch_size is not None:
            _merge(patch, {"train": {"batch_size": int(batch_size)}})
        # a ``dataset`` given is the one data source: the configuration's others are dropped
        # (None is a merge patch's removal); a single path is opened here, once per process
        self.dataset_path = None
        if isinstance(dataset, (list, tuple)):
            _merge(patch, {"data": {"dataset": None, "datasets": _mixture_entries(dataset), "fixed_pairs": None}})
        elif dataset is not None:
            self.dataset_path = _dataset_path(dataset)
            _merge(patch, {"data": {"dataset": self.dataset_path, "datasets": None, "fixed_pairs": None}})
        if path:
            self._config_path, self._config_json = path, _json.dumps(patch)
        else:
            doc = _merge(doc, patch)
            for key in ("dataset", "datasets", "fixed_pairs"):
                if doc.get("data", {}).get(key, 0) is None:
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
        self.shared_slots = bool(shared_slots)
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
            ds = _gala.Dataset(self.dataset_path, True, False) if self.dataset_path else None
            self._sampler = _gala.PairSampler(ds, self._config_path, self._config_json)
            self._pid = _os.getpid()
        return self._sampler

    @property
    def datasets(self):
        """The mixture's entries as dicts (``path``, ``weight``, ``name``: the keys of
        gala-train's log line counts); [] for one dataset."""
        return self.sampler.datasets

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
            arrays = loader.next()
            out = self._worker_ring(arrays).fill(arrays) if info is not None and self.shared_slots else None
            if out is None:
                out = PairBatch((k, _tensor(v)) for k, v in arrays.items())
            out["batch_index"] = b
            yield out

    def _worker_ring(self, arrays):
        ring = _worker_rings.get(id(self))
        if ring is None:
            size = sum(_align(a.nbytes, 8) for a in arrays.values())
            ring = _SlotRing.create(size) or _NoRing()
            _worker_rings[id(self)] = ring
        return ring

    def __getstate__(self):  # for spawned workers: the C++ sampler is reopened there
        state = dict(self.__dict__)
        state["_sampler"] = None
        state["_pid"] = None
        return state
