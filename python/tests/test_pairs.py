"""gala.torch.PairDataset draws gala-train's pairs: the same as gala-pairs for the same
sampler options, the same batches whatever the worker count, split across ranks."""

import json

import numpy as np
import pytest

import gala
from conftest import run_tool

torch = pytest.importorskip("torch")
from gala.torch import PairDataset  # noqa: E402

CONFIG = {"seed": 7, "data": {"num_points": 64, "interval": {"min": 1, "max": 6}, "reverse_probability": 0.3},
          "train": {"batch_size": 8, "steps": 6}}
PAIR_KEYS = ["start", "goal", "valid", "duplicated", "episode", "start_frame", "goal_frame", "reversed"]


def test_batches_are_the_pairs_gala_pairs_writes_for_the_same_options(example, tmp_path):
    before = json.dumps(CONFIG)
    pairs = PairDataset(example, CONFIG)
    assert json.dumps(CONFIG) == before  # the caller's configuration is left as it was
    out = tmp_path / "pairs.gpairs"
    # batch 2 = global pairs [16, 24)
    run_tool("gala-pairs", example, out, "--first", 16, "--count", 8, "--points", 64, "--seed", 7, "--min", 1,
             "--max", 6, "--reverse-probability", 0.3)
    ref = gala.read_pairs(out)
    batch = pairs.batch(2)
    assert batch["start"].shape == (8, 2, 64, 3) and batch["start"].dtype == torch.float32
    for key in PAIR_KEYS:
        np.testing.assert_array_equal(batch[key].numpy(), ref[key], err_msg=key)
    np.testing.assert_array_equal(batch["normalization"].numpy(), ref["normalization"])
    np.testing.assert_array_equal(batch["augmentation"].numpy(), ref["augmentation"])
    assert ref["description"]["sampler"]["seed"] == 7
    # the pairs are real draws: goals after starts within the interval, some reversed
    assert ((batch["goal_frame"] - batch["start_frame"]).abs() <= 6).all()
    assert (batch["goal_frame"] != batch["start_frame"]).all()


def test_a_gala_train_yaml_file_gives_the_same_batches_as_the_dict(example, tmp_path):
    config = tmp_path / "train.yaml"
    config.write_text("seed: 7\n"
                      "data:\n  dataset: somewhere/else\n  num_points: 64\n  interval: {min: 1, max: 6}\n"
                      "  reverse_probability: 0.3\n"
                      "train: {batch_size: 8, steps: 6}\n")
    from_file = PairDataset(gala.Dataset(example), config)
    from_dict = PairDataset(example, CONFIG)
    for key in PAIR_KEYS:
        np.testing.assert_array_equal(from_file.batch(1)[key], from_dict.batch(1)[key])
    assert len(from_file) == 6 and from_file.batch_size == 8


def test_the_dataset_given_replaces_a_mixture_or_pair_file_of_the_configuration(example, tmp_path):
    # gala-train's data.datasets (a mixture) and data.fixed_pairs are data sources too: the
    # dataset given replaces them, in a file as in a dict
    config = tmp_path / "mixture.yaml"
    config.write_text("seed: 7\n"
                      "data:\n  datasets:\n    - {path: robots/, weight: 2}\n    - {path: humans/}\n"
                      "  num_points: 64\n  interval: {min: 1, max: 6}\n  reverse_probability: 0.3\n"
                      "train: {batch_size: 8, steps: 6}\n")
    plain = PairDataset(example, CONFIG)
    from_file = PairDataset(example, config)
    with_pairs = PairDataset(example, {**CONFIG, "data": {**CONFIG["data"], "fixed_pairs": "x.gpairs"}})
    for key in PAIR_KEYS:
        np.testing.assert_array_equal(from_file.batch(1)[key], plain.batch(1)[key], err_msg=key)
        np.testing.assert_array_equal(with_pairs.batch(1)[key], plain.batch(1)[key], err_msg=key)


@pytest.fixture(scope="module")
def two_datasets(tmp_path_factory):
    """A grippers-only and a hands-only dataset (another seed), for mixtures."""
    root = tmp_path_factory.mktemp("mixture")
    run_tool("gala-make-example", root / "grippers", "--grippers", 3, "--hands", 0, "--frames", 12, "--seed", 3)
    run_tool("gala-make-example", root / "hands", "--grippers", 0, "--hands", 2, "--frames", 12, "--seed", 5)
    return root / "grippers", root / "hands"


def test_a_mixture_draws_each_dataset_by_its_weight(two_datasets):
    grippers, hands = two_datasets
    pairs = PairDataset([(grippers, 3), {"path": hands, "name": "humans"}], CONFIG, batch_size=500)
    assert [(d["weight"], d["name"]) for d in pairs.datasets] == [(3.0, "grippers"), (1.0, "humans")]
    ids = {i: gala.Dataset(p).episode_ids for i, p in enumerate(two_datasets)}
    drawn = np.concatenate([pairs.batch(b)["dataset"].numpy() for b in range(20)])
    assert drawn.shape == (10000,)
    # 3 : 1 over 10 000 pairs, within the 2 points
    assert abs(np.mean(drawn == 0) - 0.75) < 0.02
    # the episode ordinal counts the first entry's episodes, then the second's
    batch = pairs.batch(0)
    n0 = len(ids[0])
    for d, e in zip(batch["dataset"].tolist(), batch["episode"].tolist()):
        assert (e < n0) == (d == 0)
        assert pairs.sampler.episode_id(e) == ids[d][e - (0 if d == 0 else n0)]


def test_a_mixture_in_the_configuration_is_the_data_source_when_no_dataset_is_given(two_datasets, tmp_path):
    grippers, hands = two_datasets
    config = tmp_path / "mixture.yaml"
    # relative paths resolve against the file's folder, as gala-train resolves them
    rel = [__import__("os").path.relpath(p, tmp_path) for p in two_datasets]
    config.write_text("seed: 7\n"
                      f"data:\n  datasets:\n    - {{path: {rel[0]}, weight: 3}}\n"
                      f"    - {{path: {rel[1]}, interval: {{min: 2, max: 3}}}}\n"
                      "  num_points: 64\n  interval: {min: 1, max: 6}\n  reverse_probability: 0.3\n"
                      "train: {batch_size: 8, steps: 6}\n")
    from_file = PairDataset(None, config)
    from_list = PairDataset([(grippers, 3), {"path": hands, "interval": {"min": 2, "max": 3}}], CONFIG)
    assert from_file.dataset_path is None and len(from_file.datasets) == 2
    for b in range(6):
        x, y = from_file.batch(b), from_list.batch(b)
        for key in PAIR_KEYS + ["dataset"]:
            np.testing.assert_array_equal(x[key], y[key], err_msg=key)
    # each entry keeps its own interval rule
    both = [from_list.batch(b) for b in range(6)]
    span = np.concatenate([(b["goal_frame"] - b["start_frame"]).abs().numpy() for b in both])
    which = np.concatenate([b["dataset"].numpy() for b in both])
    assert (span[which == 1] >= 2).all() and (span[which == 1] <= 3).all()
    assert (span[which == 0] == 1).any()
    # a DataLoader's workers open the mixture again and give the same batches
    loaded = collect(torch.utils.data.DataLoader(from_file, batch_size=None, num_workers=2))
    for b in loaded:
        assert torch.equal(b["start"], from_list.batch(b["batch_index"])["start"])
        assert torch.equal(b["dataset"], from_list.batch(b["batch_index"])["dataset"])


def test_a_bad_mixture_entry_is_named(two_datasets):
    grippers, hands = two_datasets
    with pytest.raises(ValueError, match="at least one dataset"):
        PairDataset([], CONFIG)
    with pytest.raises(ValueError, match="entry 1 is a tuple of 3 values"):
        PairDataset([grippers, (hands, 1, 2)], CONFIG)
    with pytest.raises(ValueError, match="entry 0 has no 'path'"):
        PairDataset([{"weight": 2}], CONFIG)
    # what gala-train refuses is refused with its key
    with pytest.raises(gala.InvalidArgumentError) as e:
        PairDataset([grippers, (hands, -1)], CONFIG)
    assert e.value.field == "/data/datasets/1/weight"
    with pytest.raises(gala.NotFoundError) as e:
        PairDataset([grippers, hands.parent / "missing"], CONFIG)
    assert e.value.field == "/data/datasets/1/path" and "missing" in str(e.value)


def test_a_mixtures_batches_are_the_ones_gala_train_counts(two_datasets, tmp_path):
    # gala-train logs each step's pairs per entry: PairDataset's batch k holds the same counts
    grippers, hands = two_datasets
    config = tmp_path / "train.yaml"
    config.write_text("seed: 4\ndevice: cpu\nthreads: 1\n"
                      f"data:\n  datasets:\n    - {{path: {grippers}}}\n    - {{path: {hands}, weight: 2}}\n"
                      "  num_points: 32\n  interval: {min: 1, max: 4}\n  loader_threads: 1\n"
                      "model:\n  encoder: {centroids: 8, neighbours: 8, width: 16}\n  dim: 16\n  heads: 2\n"
                      "  layers: 1\n  latent_tokens: 2\n  code_dim: 8\n  codebook_size: 16\n  decoder_width: 16\n"
                      "train: {steps: 3, batch_size: 8, log_every: 1, checkpoint_every: 0}\n")
    out = tmp_path / "run"
    run_tool("gala-train", config, "--output", out)
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    pairs = PairDataset(None, config)
    assert [line["step"] for line in log] == [1, 2, 3] and len(pairs) == 3
    for step, line in enumerate(log):
        counts = np.bincount(pairs.batch(step)["dataset"].numpy(), minlength=2)
        assert line["datasets"] == {k: int(n) for k, n in zip(("grippers", "hands"), counts) if n}, step


def collect(loader):
    return [{k: v.clone() if hasattr(v, "clone") else v for k, v in b.items()} for b in loader]


def test_dataloader_batches_do_not_depend_on_the_number_of_workers(example):
    pairs = PairDataset(example, CONFIG)
    serial = collect(torch.utils.data.DataLoader(pairs, batch_size=None, num_workers=0))
    parallel = collect(torch.utils.data.DataLoader(pairs, batch_size=None, num_workers=2))
    threaded = collect(torch.utils.data.DataLoader(PairDataset(example, CONFIG, threads=2, prefetch=3),
                                                   batch_size=None, num_workers=0))
    assert [b["batch_index"] for b in serial] == [b["batch_index"] for b in parallel] == list(range(6))
    assert [b["batch_index"] for b in threaded] == list(range(6))
    for a, b in zip(serial, threaded):
        for key in PAIR_KEYS:
            assert torch.equal(a[key], b[key]), key
    for a, b in zip(serial, parallel):
        for key in PAIR_KEYS:
            assert torch.equal(a[key], b[key]), key
    # and the batches differ from each other (distinct draws)
    assert not torch.equal(serial[0]["start"], serial[1]["start"])


def in_ring(tensor, rings):
    """The mapped worker ring whose shared memory holds ``tensor``, or None."""
    for ring in rings:
        origin = np.frombuffer(ring.mm, dtype=np.uint8, count=1).ctypes.data
        if origin <= tensor.data_ptr() < origin + len(ring.mm):
            return ring
    return None


def test_worker_batches_come_through_shared_memory_slots_freed_when_the_batch_goes(example):
    import gc
    import os

    import gala.torch as gt
    config = {**CONFIG, "train": {"batch_size": 8, "steps": 40}}
    whole = PairDataset(example, config)
    before = set(gt._mapped_rings)
    loader = torch.utils.data.DataLoader(PairDataset(example, config), batch_size=None, num_workers=2,
                                         persistent_workers=True)
    # epoch 1 holds every batch: the 2 × 8 slots fill up, the other batches take torch's
    # queue path, and no held batch is overwritten by a later one
    held = list(loader)
    rings = [gt._mapped_rings[p] for p in set(gt._mapped_rings) - before]
    assert len(rings) == 2  # one ring per worker, mapped once
    assert sum(in_ring(b["start"], rings) is not None for b in held) == 2 * gt._RING_SLOTS
    assert sum(int(r.flags.sum()) for r in rings) == 2 * gt._RING_SLOTS  # every slot in use
    for b in held:
        ref = whole.batch(b["batch_index"])
        for key in PAIR_KEYS + ["normalization", "augmentation"]:
            assert torch.equal(b[key], ref[key]), key
    # the files are gone from /dev/shm as soon as the training process has mapped them
    assert not any(os.path.exists(r.path) for r in rings)
    del held, b
    gc.collect()
    assert sum(int(r.flags.sum()) for r in rings) == 0  # the slots are free again
    # epoch 2 lets each batch go: every one comes through a slot of the same rings
    for b in loader:
        assert in_ring(b["start"], rings) is not None
        assert torch.equal(b["goal"], whole.batch(b["batch_index"])["goal"])
    assert set(gt._mapped_rings) - before == {r.path for r in rings}
    workers = [int(os.path.basename(r.path).split("-")[2]) for r in rings]
    del loader
    gc.collect()
    assert not [f for f in os.listdir("/dev/shm") if any(f.startswith(f"gala-batches-{w}-") for w in workers)]


def test_a_slot_batch_changed_in_the_worker_travels_packed_and_frees_its_slot(example, monkeypatch):
    # what a worker does, in this process: a batch filled into a slot travels as a slot
    # message; one that code in the worker changed (a tensor added) travels packed, and
    # its slot is free again at once, so such batches do not use up the ring
    import gc
    import pickle

    import gala.torch as gt
    pairs = PairDataset(example, CONFIG)
    arrays = pairs.sampler.batch(0, 8)
    ring = gt._SlotRing.create(sum(gt._align(a.nbytes, 8) for a in arrays.values()))
    assert ring is not None
    monkeypatch.setitem(gt._worker_rings, "test", ring)
    plain = ring.fill(arrays)
    plain["batch_index"] = 0
    k = int(np.flatnonzero(ring.flags)[0])
    received = pickle.loads(pickle.dumps(plain))
    assert in_ring(received["start"], [gt._mapped_rings[ring.path]]) is not None
    assert torch.equal(received["start"], pairs.batch(0)["start"]) and received["batch_index"] == 0
    assert ring.flags[k] == 1
    del received
    gc.collect()
    assert ring.flags[k] == 0  # the receiver's last view went: the slot is free
    changed = ring.fill(arrays)
    changed["batch_index"] = 0
    changed["noise"] = torch.zeros(3)
    assert int(ring.flags.sum()) == 1
    received = pickle.loads(pickle.dumps(changed))
    assert int(ring.flags.sum()) == 0  # packed: the slot was released when it was pickled
    assert in_ring(received["start"], [gt._mapped_rings[ring.path]]) is None
    assert torch.equal(received["goal"], pairs.batch(0)["goal"]) and torch.equal(received["noise"], torch.zeros(3))


def test_workers_without_shared_memory_send_the_same_batches_through_torchs_queue(example, monkeypatch):
    import gala.torch as gt
    monkeypatch.setattr(gt, "_SHM_DIR", "/nonexistent-gala-shm")  # the forked workers see it too
    whole = PairDataset(example, CONFIG)
    rings = list(gt._mapped_rings.values())
    for shared in (True, False):
        got = [b for b in torch.utils.data.DataLoader(PairDataset(example, CONFIG, shared_slots=shared),
                                                      batch_size=None, num_workers=2)]
        assert [b["batch_index"] for b in got] == list(range(6))
        for b in got:
            assert in_ring(b["start"], list(gt._mapped_rings.values())) is None
            for key in PAIR_KEYS:
                assert torch.equal(b[key], whole.batch(b["batch_index"])[key]), key
    assert list(gt._mapped_rings.values()) == rings  # no ring was made


def test_ranks_take_interleaved_batches(example):
    whole = PairDataset(example, CONFIG)
    ranks = [PairDataset(example, CONFIG, rank=r, world_size=2) for r in range(2)]
    assert [list(r.batch_indices()) for r in ranks] == [[0, 2, 4], [1, 3, 5]]
    for r in ranks:
        seen = []
        for b in torch.utils.data.DataLoader(r, batch_size=None, num_workers=2):
            assert torch.equal(b["start"], whole.batch(b["batch_index"])["start"])
            seen.append(b["batch_index"])
        assert seen == list(r.batch_indices())
    assert len(ranks[0]) == 3
    resumed = PairDataset(example, CONFIG, first_batch=4)
    assert [b["batch_index"] for b in resumed] == [4, 5]


def test_images_travel_with_the_pairs_of_a_visual_configuration(example):
    config = json.loads(json.dumps(CONFIG))
    config["data"].update({"camera": "synthetic_cam", "image_size": 16})
    config["model"] = {"visual": {"enabled": True}}
    batch = PairDataset(example, config).batch(0)
    assert batch["start_image"].shape == (8, 16, 16, 3) and batch["start_image"].dtype == torch.uint8
    assert batch["image_valid"].all()
    assert batch["start_image"].float().std() > 0
    # without the visual branch gala-train decodes no images, and neither does the dataset
    assert "start_image" not in PairDataset(example, CONFIG).batch(0)


def test_a_bad_configuration_names_the_key(example):
    bad = json.loads(json.dumps(CONFIG))
    bad["data"]["num_points"] = -3
    with pytest.raises(gala.InvalidArgumentError) as e:
        PairDataset(example, bad)
    assert e.value.field == "/data/num_points"
    with pytest.raises(ValueError):
        PairDataset(example, CONFIG, rank=2, world_size=2)


def test_a_batch_pickles_as_one_buffer_and_back_to_the_same_tensors(example):
    import pickle

    batch = PairDataset(example, CONFIG).batch(3)
    back = pickle.loads(pickle.dumps(batch))
    assert set(back) == set(batch) and back["batch_index"] == 3
    for key, value in batch.items():
        if isinstance(value, torch.Tensor):
            assert back[key].dtype == value.dtype and torch.equal(back[key], value), key
    # all of them views of one storage (what makes a DataLoader worker's queue cheap)
    assert back["start"].storage().data_ptr() == back["episode"].storage().data_ptr()
