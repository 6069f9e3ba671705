#!/usr/bin/env python3
"""Figures of the gala Python package (docs/python.md, "Speed"), on a dataset written by
gala-make-example in a temporary folder:

1. reading every cloud of a dataset from Python: gala.Dataset per-frame views, whole-side
   views, and a plain numpy.memmap reader written from docs/formats/shard.md (array
   offsets from the episode headers), each touching every point (a sum per cloud);
2. pairs/s: the C++ sampler called from Python on 1 and 2 threads (the GIL is released,
   as the C++ loader's threads run); gala.torch.PairDataset iterated in the process with
   the C++ loader's 2 threads; and PairDataset through a DataLoader with 2 workers.

    .venv/bin/python python/bench/python_bench.py [--episodes 40] [--frames 100] [--repeats 3]
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import gala

ROOT = pathlib.Path(__file__).resolve().parents[2]
BLOCK_HEADER_BYTES = 64  # docs/formats/shard.md: every block starts with a 64-byte header


def best_of(repeats, fn):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def read_gala(path, verify):
    def run():
        ds = gala.Dataset(path, verify_checksums=verify)
        total = 0.0
        for ep in ds:
            for f in range(ep.num_frames):
                for side in gala.SIDES:
                    total += float(ep.points(f, side).sum())
        return total
    return run


def read_gala_sides(path):
    def run():
        ds = gala.Dataset(path, verify_checksums=False)
        total = 0.0
        for ep in ds:
            for side in gala.SIDES:
                clouds = ep.clouds(side)
                for f in range(ep.num_frames):
                    total += float(clouds[f].sum())
        return total
    return run


def memmap_layout(path):
    """(shard path, [(T, N, {side: float offset})]) from the episode headers, as an outside
    reader would get it; gala is used here only to fetch the header JSON."""
    ds = gala.Dataset(path, verify_checksums=False)
    episodes = []
    for ep in ds:
        h = ep.header
        offsets = {a["name"].split("/")[1]: (a["offset"] + BLOCK_HEADER_BYTES) // 4
                   for a in h["arrays"] if a["name"].startswith("points/")}
        episodes.append((h["num_frames"], h["num_points"], offsets))
    return ds.shard_paths[0], episodes


def read_memmap(shard, episodes):
    def run():
        data = np.memmap(shard, dtype="<f4", mode="r")
        total = 0.0
        for T, N, offsets in episodes:
            for f in range(T):
                for side in gala.SIDES:
                    if side in offsets:  # a side that is not stored is all zero
                        o = offsets[side] + f * N * 3
                        total += float(data[o:o + N * 3].reshape(N, 3).sum())
        return total
    return run


def pairs_threads(sampler, batch, batches, threads):
    def run():
        def work(k):
            for b in range(k, batches, threads):
                sampler.batch(b * batch, batch)
        ts = [threading.Thread(target=work, args=(k,)) for k in range(threads)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
    return run


class _EmptyItems:
    """An IterableDataset of payload-free dicts the size of a slot message: what torch's
    DataLoader alone costs per item (built lazily: torch is imported after the readers)."""

    def __new__(cls, count):
        import torch

        class Items(torch.utils.data.IterableDataset):
            def __iter__(self):
                info = torch.utils.data.get_worker_info()
                layout = [("start", "<f4", (32, 2, 256, 3), 0)] * 11
                for i in range(info.id, count, info.num_workers):
                    yield {"batch_index": i, "path": "/dev/shm/gala-batches-0-0", "slot": 3, "layout": layout}
        return Items()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=40, help="episodes (half grippers, half two-hand)")
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--batches", type=int, default=200, help="pair batches per measurement")
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--bin", default=os.environ.get("GALA_BIN", str(ROOT / "build" / "bin")))
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "ds"
        half = args.episodes // 2
        subprocess.run([str(pathlib.Path(args.bin) / "gala-make-example"), str(path), "--grippers", str(half),
                        "--hands", str(args.episodes - half), "--frames", str(args.frames)], check=True,
                       capture_output=True)
        ds = gala.Dataset(path)
        clouds = sum(ep.num_frames for ep in ds) * 2
        size_mb = sum(os.path.getsize(p) for p in ds.shard_paths) / 1e6
        print(f"dataset: {len(ds)} episodes, {clouds} clouds of 1024 points, {size_mb:.0f} MB")
        read_memmap(*memmap_layout(path))()  # warm the page cache
        ref = read_memmap(*memmap_layout(path))()
        for name, fn in [("gala.Dataset points(f, side), checksums verified", read_gala(path, True)),
                         ("gala.Dataset points(f, side), no verification", read_gala(path, False)),
                         ("gala.Dataset clouds(side)[f], no verification", read_gala_sides(path)),
                         ("numpy.memmap slices", read_memmap(*memmap_layout(path)))]:
            assert abs(fn() - ref) <= 1e-6 * abs(ref) + 1e-3, name  # the same points were read
            t = best_of(args.repeats, fn)
            print(f"read every cloud, {name}: {clouds / t:,.0f} clouds/s ({t * 1e3:.0f} ms)")

        import torch
        from gala.torch import PairDataset

        torch.set_num_threads(1)
        config = {"seed": 1, "data": {"num_points": 256, "interval": {"min": 2, "max": 10}},
                  "train": {"batch_size": args.batch_size, "steps": args.batches}}
        pairs = PairDataset(path, config)
        pairs_n = args.batches * args.batch_size
        rates = {}
        for threads in (1, 2):
            t = best_of(args.repeats, pairs_threads(pairs.sampler, args.batch_size, args.batches, threads))
            rates[threads] = pairs_n / t
            print(f"pairs, C++ sampler on {threads} thread(s): {rates[threads]:,.0f} pairs/s")

        threaded = PairDataset(path, config, threads=2)

        def in_process():
            for _ in threaded:
                pass
        t = best_of(args.repeats, in_process)
        print(f"pairs, PairDataset(threads=2) iterated in the process (DataLoader num_workers=0): "
              f"{pairs_n / t:,.0f} pairs/s ({100 * pairs_n / t / rates[2]:.0f}% of the C++ sampler on 2 threads)")

        # steady state: persistent workers, timed from the second pass on (the first starts
        # the workers, each of which opens the dataset and its own sampler); batches reach
        # the training process through the workers' shared-memory slots (the default) or
        # through torch's queue path
        for shared in (True, False):
            dataset = PairDataset(path, config, shared_slots=shared)
            loader = torch.utils.data.DataLoader(dataset, batch_size=None, num_workers=2, persistent_workers=True)
            t0 = time.perf_counter()
            for _ in loader:
                pass
            first = time.perf_counter() - t0

            def epoch():
                for _ in loader:
                    pass
            t = best_of(args.repeats, epoch)
            how = "shared-memory slots" if shared else "shared_slots=False"
            print(f"pairs, PairDataset + DataLoader(num_workers=2), {how}: {pairs_n / t:,.0f} pairs/s "
                  f"({100 * pairs_n / t / rates[2]:.0f}% of the C++ sampler on 2 threads); "
                  f"first pass incl. worker start-up {pairs_n / first:,.0f} pairs/s")
            del loader

        # torch's own cost per item: 2 workers that yield payload-free dicts
        items = 10 * args.batches
        loader = torch.utils.data.DataLoader(_EmptyItems(items), batch_size=None, num_workers=2,
                                             persistent_workers=True)
        for _ in loader:
            pass

        def drain():
            for _ in loader:
                pass
        t = best_of(args.repeats, drain)
        print(f"DataLoader(num_workers=2) of payload-free items (torch's per-item cost): {items / t:,.0f} items/s "
              f"= {args.batch_size * items / t:,.0f} pairs/s at B = {args.batch_size} with no work per batch")


if __name__ == "__main__":
    sys.exit(main())
