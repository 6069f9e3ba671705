#!/usr/bin/python3
"""The GALA paper's study (questions Q1 and Q2, Sections IV-B and IV-C) in one command.

    scripts/study.py [--preset small|large] [--out DIR] [--bin DIR] [--seeds N] ...

Stages: synthesise a multi-embodiment benchmark in the real raw layouts (gala-synth) →
convert every embodiment (sample-once clouds, and per-frame resampled ones for that
ablation) → combine and check → train each method for every seed (gala-train on
configs/paper.yaml) → encode (gala-encode) → probe (gala-probe) → retrieve
(gala-retrieval, both tracks) → report (Markdown tables laid out as the paper's Tables I
and II, mean ± std over seeds, and PNG plots). A finished stage is not redone: each
writes a marker under OUT/.stages with the key of what it was run with; run the same
command again to resume after an interruption. docs/study.md describes every stage, file
and figure.
"""
import argparse
import hashlib
import json
import math
import os
import shlex
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# The training settings of each preset on top of configs/paper.yaml (--set KEY=VALUE).
# `small` is a demonstration sized for two cores; `large` keeps the paper's N = 1024.
PRESETS = {
    "small": {
        "synth": ["--preset", "small"],
        "steps": 100,
        "horizon": 8,
        "probe_epochs": 60,
        # the sizes of examples/train_tiny.yaml: about 0.2 s a step on one of two cores
        "train": [
            "data.num_points=128", "data.interval.max=10", "data.image_size=32", "data.loader_threads=1",
            "model.encoder.centroids=16", "model.encoder.neighbours=16", "model.encoder.width=32",
            "model.dim=32", "model.heads=2", "model.layers=1", "model.latent_tokens=2", "model.code_dim=16",
            "model.decoder_width=32", "model.codebook_size=32", "model.language_buckets=64",
            "model.visual.width=16", "model.visual.latent_tokens=2", "model.visual.code_dim=16",
            "model.visual.codebook_size=32", "train.batch_size=16", "train.warmup_steps=10",
            "train.log_every=20", "train.checkpoint_every=0",
        ],
        # guesses for the ETA before a job of the kind has run (seconds)
        "guess": {"synth": 10, "convert": 5, "train": 30, "encode": 8, "probe": 10, "retrieve": 2, "features": 2},
    },
    # the large benchmark with the small preset's model, trained 15 times as long: the
    # largest study two cores finish in about an hour (docs/study.md has its tables)
    "medium": {
        "synth": ["--preset", "large"],
        "steps": 1500,
        "horizon": 15,
        "probe_epochs": 100,
        "train": None,  # the small preset's settings, below
        "guess": {"synth": 5, "convert": 15, "train": 180, "encode": 20, "probe": 30, "retrieve": 2, "features": 5},
    },
    "large": {
        "synth": ["--preset", "large"],
        "steps": 3000,
        "horizon": 15,
        "probe_epochs": 200,
        "train": ["train.checkpoint_every=500"],
        "guess": {"synth": 120, "convert": 60, "train": 3600, "encode": 300, "probe": 120, "retrieve": 10,
                  "features": 10},
    },
}

PRESETS["medium"]["train"] = [("data.interval.max=15" if k == "data.interval.max=10" else k)
                              for k in PRESETS["small"]["train"]]

# The methods of Tables I and II. `set`: gala-train settings; `clouds`: which conversion
# the method trains and is scored on; `native`: no model, the joint-state change itself.
METHODS = {
    "gala": {"label": "GALA", "set": [], "clouds": "sample_once"},
    "gala_no_pc": {"label": "GALA w/o PC", "set": ["model.point_clouds=false"], "clouds": "sample_once",
                   "needs_images": True},
    "gala_no_uemr": {"label": "GALA w/o UEMR", "set": ["model.uemr=false"], "clouds": "sample_once"},
    "gala_resampled": {"label": "GALA, per-frame resampled clouds", "set": [], "clouds": "resampled"},
    "native": {"label": "Native kinematics", "native": True, "clouds": "sample_once"},
}
RETRIEVAL_LABELS = ("grasp", "hold", "release")
CAMERA = "ego"  # the stream gala-convert --render-camera adds to every converted episode  # the paper's three classes (Sec. IV-C)


def retrieval_embodiment(name):
    """The hand model an embodiment name stands for in retrieval: a trailing mount suffix
    (`_arm`) and then a side suffix (`_left`, `_right`) are dropped, so xhand_left,
    xhand_right and xhand_right_arm are all `xhand`. The arm-mounted hand has the same
    fingers and the same wrist-centred cloud: counting it as another embodiment would
    score matches between one hand model as cross-embodiment retrieval."""
    for suffixes in (("_arm",), ("_left", "_right")):
        for suffix in suffixes:
            if name.endswith(suffix):
                name = name[: -len(suffix)]
                break
    return name


def fmt_seconds(s):
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class Study:
    def __init__(self, args):
        self.args = args
        self.preset = PRESETS[args.preset]
        self.out = Path(args.out).resolve()
        self.bin = Path(args.bin).resolve()
        self.steps = args.steps if args.steps is not None else self.preset["steps"]
        self.horizon = self.preset["horizon"]
        self.seeds = list(range(args.seeds))
        self.methods = [m for m in (args.methods.split(",") if args.methods else METHODS)]
        for m in self.methods:
            if m not in METHODS:
                sys.exit(f"study: error: unknown method '{m}' (known: {', '.join(METHODS)})")
        self.started = time.monotonic()
        self.durations = {}  # kind → measured seconds of finished jobs
        self.pending = {"synth": 1}  # kind → jobs still to run
        (self.out / ".stages").mkdir(parents=True, exist_ok=True)
        (self.out / "logs").mkdir(exist_ok=True)

    # ---- running jobs, with progress and resumption

    def plan(self):
        """Counts every job of every stage, for the ETA (after the benchmark's plan is read)."""
        methods = self.active_methods()
        trained = [m for m in methods if not METHODS[m].get("native")]
        variants = {METHODS[m]["clouds"] for m in methods}
        runs = sum(len(self.seeds_of(m)) for m in methods)
        self.pending.update({
            "convert": (len(self.plan_doc["groups"]) + 1) * len(variants),
            "train": len(trained) * len(self.seeds),
            "encode": 2 * len(trained) * len(self.seeds),
            "features": 2 if "native" in methods else 0,
            "probe": runs + 1,
            "retrieve": 2 * runs - (1 if "native" in methods else 0),
        })

    def eta(self):
        left = 0.0
        for kind, n in self.pending.items():
            done = self.durations.get(kind)
            per = statistics.mean(done) if done else self.preset["guess"].get(kind, 10)
            left += n * per
        return left

    def job(self, kind, name, key, fn):
        """Runs fn() unless OUT/.stages/<name>.json records the same key."""
        marker = self.out / ".stages" / (name.replace("/", "_") + ".json")
        key = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        self.pending[kind] = max(0, self.pending.get(kind, 0) - 1)
        if marker.exists() and json.loads(marker.read_text()).get("key") == key:
            self.say(f"{name}: done before, kept")
            return
        self.say(f"{name} ...")
        t0 = time.monotonic()
        fn()
        dt = time.monotonic() - t0
        self.durations.setdefault(kind, []).append(dt)
        marker.write_text(json.dumps({"key": key, "seconds": round(dt, 3)}) + "\n")
        self.say(f"{name}: {dt:.1f} s")

    def say(self, text):
        if self.args.quiet:
            return
        elapsed = time.monotonic() - self.started
        print(f"study: [{fmt_seconds(elapsed)} elapsed, ETA {fmt_seconds(self.eta())}] {text}", file=sys.stderr,
              flush=True)

    def tool(self, name, *argv, log=None, stdout_to=None):
        """Runs a gala tool, its output appended to OUT/logs/<log>; stdout into `stdout_to` if given."""
        cmd = [str(self.bin / name)] + [str(a) for a in argv]
        log = self.out / "logs" / (log or name + ".log")
        with open(log, "a") as f:
            f.write("$ " + " ".join(shlex.quote(c) for c in cmd) + "\n")
            f.flush()
            if stdout_to:
                with open(str(stdout_to) + ".tmp", "w") as o:
                    r = subprocess.run(cmd, stdout=o, stderr=f)
                if r.returncode == 0:
                    os.replace(str(stdout_to) + ".tmp", stdout_to)
            else:
                r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
        if r.returncode != 0:
            tail = log.read_text().splitlines()[-15:]
            sys.exit(f"study: error: {name} failed (exit {r.returncode}); last lines of {log}:\n" + "\n".join(tail))

    # ---- the stages

    def synthesise(self):
        synth = self.out / "synth"
        argv = [synth, *self.preset["synth"], "--seed", self.args.data_seed, "--embodiments", ROOT / "embodiments",
                "-q"]
        self.job("synth", "synthesise", [str(a) for a in argv], lambda: self.fresh(synth, "gala-synth", *argv))
        self.plan_doc = json.loads((synth / "synth.json").read_text())
        self.plan()

    def fresh(self, folder, tool, *argv, log=None):
        shutil.rmtree(folder, ignore_errors=True)
        self.tool(tool, *argv, log=log)

    def convert(self):
        groups = self.plan_doc["groups"]
        variants = {"sample_once": ("data", []), "resampled": ("data-resampled", ["--fps-oversample", "2"])}
        needed = {METHODS[m]["clouds"] for m in self.methods}
        self.datasets = {}
        for variant in sorted(needed):
            folder, extra = variants[variant]
            outs = []
            for g in groups:
                args = [a.replace("{embodiments}", str(ROOT / "embodiments")) for a in g["convert"]]
                # inputs are relative to the synth folder: run from there
                out = self.out / folder / g["output"]
                # one camera stream rendered from the clouds for every embodiment: the visual branch
                argv = args + ["-o", out, "--quiet", "--render-camera", CAMERA, "--render-size", 64] + extra
                self.job("convert", f"convert {variant} {g['output']}", [str(a) for a in argv] + [self.plan_key()],
                         lambda argv=argv, out=out: self.convert_one(out, argv))
                outs.append(out)
            combined = self.out / folder / "all"
            probe = [o for g, o in zip(groups, outs) if self.probe_group() in g["output"]]
            self.job("convert", f"combine {variant}", [str(o) for o in outs] + [self.plan_key()],
                     lambda outs=outs, combined=combined, probe=probe: (
                         self.combine(combined, outs), self.combine(self.out / folder / "probe", probe)))
            self.datasets[variant] = {"all": combined, "probe": self.out / folder / "probe"}

    def plan_key(self):
        return hashlib.sha256((self.out / "synth" / "synth.json").read_bytes()).hexdigest()[:16]

    def convert_one(self, out, argv):
        shutil.rmtree(out, ignore_errors=True)
        cmd = [str(self.bin / "gala-convert")] + [str(a) for a in argv]
        log = self.out / "logs" / "gala-convert.log"
        with open(log, "a") as f:
            f.write("$ (cd synth) " + " ".join(shlex.quote(c) for c in cmd) + "\n")
            f.flush()
            r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=self.out / "synth")
        if r.returncode != 0:
            tail = log.read_text().splitlines()[-15:]
            sys.exit(f"study: error: gala-convert failed (exit {r.returncode}); last lines of {log}:\n" + "\n".join(tail))

    def combine(self, combined, outs):
        shutil.rmtree(combined, ignore_errors=True)
        self.tool("gala-convert", "combine", combined, *outs)
        self.tool("gala-check", "--quiet", combined)

    def camera(self):
        return CAMERA

    def active_methods(self):
        out = []
        for m in self.methods:
            if METHODS[m].get("needs_images") and not self.camera():
                continue  # the report says why it is missing
            out.append(m)
        return out

    def run_dir(self, method, seed):
        return self.out / "runs" / method / f"seed{seed}"

    def train_argv(self, m, seed):
        """gala-train's arguments for method m and seed: the preset's settings, the method's,
        then every --set of the command line."""
        run = self.run_dir(m, seed)
        data = self.datasets[METHODS[m]["clouds"]]["all"]
        settings = list(self.preset["train"]) + list(METHODS[m]["set"]) + list(self.args.set or []) + [f"seed={seed}"]
        if self.camera():
            settings.append(f"data.camera={self.camera()}")
        else:
            settings.append("model.visual.enabled=false")
        argv = [ROOT / "configs" / "paper.yaml", "--dataset", data, "--output", run, "--steps", self.steps,
                "--threads", self.args.threads, "--quiet"]
        for s in settings:
            argv += ["--set", s]
        return [str(a) for a in argv]

    def trained_key(self, m, seed):
        """What a stage that reads method m's model depends on: its training (nothing for native)."""
        return [] if METHODS[m].get("native") else self.train_argv(m, seed) + [self.plan_key()]

    def train(self):
        trained = [m for m in self.active_methods() if not METHODS[m].get("native")]
        for m in trained:
            for seed in self.seeds:
                run = self.run_dir(m, seed)
                argv = self.train_argv(m, seed)
                self.job("train", f"train {m} seed {seed}", self.trained_key(m, seed),
                         lambda run=run, argv=argv: self.fresh(run, "gala-train", *argv, log="gala-train.log"))

    def probe_group(self):
        """The probe runs on every group whose name holds --probe-group (combined)."""
        names = [g["output"] for g in self.plan_doc["groups"]]
        want = self.args.probe_group
        if not any(want in n for n in names):
            sys.exit(f"study: error: no group name holds '{want}' to probe (groups: {', '.join(names)})")
        return want

    def encode(self):
        methods = self.active_methods()
        trained = [m for m in methods if not METHODS[m].get("native")]
        annotations = self.retrieval_annotations()
        group = "probe"
        for m in trained:
            for seed in self.seeds:
                run = self.run_dir(m, seed)
                ckpt = run / "checkpoints" / "final.pt"
                ds = self.datasets[METHODS[m]["clouds"]]
                key = [self.horizon] + self.trained_key(m, seed)  # the training's key holds the data, steps and run
                self.job("encode", f"encode {m} seed {seed} (probe)", key,
                         lambda ckpt=ckpt, ds=ds, run=run: self.tool(
                             "gala-encode", ckpt, ds[group], "--horizon", self.horizon, "-o",
                             run / f"probe-h{self.horizon}.glc", "--threads", self.args.threads, "--quiet"))
                self.job("encode", f"encode {m} seed {seed} (transitions)", key,
                         lambda ckpt=ckpt, ds=ds, run=run: self.tool(
                             "gala-encode", ckpt, ds["all"], "--annotations", annotations, "--horizon", self.horizon,
                             "-o", run / "transitions.glf", "--threads", self.args.threads, "--quiet"))
        if "native" in methods:
            ds = self.datasets["sample_once"]
            run = self.run_dir("native", 0)
            run.mkdir(parents=True, exist_ok=True)
            key = [self.horizon, self.plan_key()]
            self.job("features", "native features (probe)", key, lambda: self.tool(
                "gala-features", "native", ds[group], "--horizon", self.horizon, "-o",
                run / f"probe-h{self.horizon}.glf"))
            self.job("features", "native features (transitions)", key, lambda: self.tool(
                "gala-features", "native", ds["all"], "--annotations", annotations, "--standardise", "-o",
                run / "transitions.glf"))

    def retrieval_annotations(self):
        """The paper's three classes only (finer labels stay in synth/annotations.jsonl), and one
        embodiment per hand model (retrieval_embodiment): the left, right and arm-mounted XHand are
        one embodiment, as in the paper's four (human hand, gripper, two dexterous hands)."""
        src = self.out / "synth" / "annotations.jsonl"
        dst = self.out / "annotations-retrieval.jsonl"
        out = []
        for line in src.read_text().splitlines():
            if not line.strip():
                continue
            a = json.loads(line)
            if a.get("label") not in RETRIEVAL_LABELS:
                continue
            a["embodiment"] = retrieval_embodiment(a.get("embodiment", ""))
            out.append(json.dumps(a))
        dst.write_text("\n".join(out) + "\n")
        return dst

    def inputs_of(self, method, seed, what):
        """gala-probe / gala-retrieval options giving the method's features."""
        run = self.run_dir(method, seed)
        if METHODS[method].get("native"):
            return ["--features", run / (f"probe-h{self.horizon}.glf" if what == "probe" else "transitions.glf")]
        if what == "probe":
            geo, vis = run / f"probe-h{self.horizon}.glc", run / f"probe-h{self.horizon}.visual.glc"
            flag = "--codes"
        else:
            geo, vis = run / "transitions.glf", run / "transitions.visual.glf"
            flag = "--features"
        argv = []
        for f in (vis, geo):  # State+Image+Hand (Image only without a geometric branch)
            if f.exists():
                argv += [flag, f]
        return argv

    def seeds_of(self, method):
        return [0] if METHODS[method].get("native") else self.seeds

    def evaluate(self):
        methods = self.active_methods()
        group = "probe"
        annotations = self.out / "annotations-retrieval.jsonl"
        for m in methods:
            for seed in self.seeds_of(m):
                run = self.run_dir(m, seed)
                ds = self.datasets[METHODS[m]["clouds"]]
                # native: the plan and the run folder; a trained method: its training's key, which holds them
                key = [self.horizon, self.preset["probe_epochs"]]
                key += self.trained_key(m, seed) or [self.plan_key(), str(run)]
                self.job("probe", f"probe {m} seed {seed}", key, lambda m=m, seed=seed, run=run, ds=ds: self.tool(
                    "gala-probe", ds[group], *self.inputs_of(m, seed, "probe"), "--horizon", self.horizon,
                    "--epochs", self.preset["probe_epochs"], "--seeds", 3, "--json", run / "probe.json", "-q"))
                # the native baseline has no human counterpart: robot-only track (as in the paper)
                for track in (("robot-only",) if METHODS[m].get("native") else ("all", "robot-only")):
                    self.job("retrieve", f"retrieve {m} seed {seed} ({track})", key + [track],
                             lambda m=m, seed=seed, run=run, ds=ds, track=track: self.tool(
                                 "gala-retrieval", "--annotations", annotations, "--dataset", ds["all"],
                                 *self.inputs_of(m, seed, "retrieve"), "--track", track, "--json",
                                 *(["--allow-zero-features"] if METHODS[m].get("native") else []),
                                 stdout_to=run / f"retrieval-{track}.json"))
        # the probe's floor: the start state alone
        state = self.out / "runs" / "state_only" / "probe.json"
        state.parent.mkdir(parents=True, exist_ok=True)
        self.job("probe", "probe state only", [self.plan_key(), self.horizon, self.preset["probe_epochs"]],
                 lambda: self.tool("gala-probe", self.datasets["sample_once"][group], "--horizon", self.horizon,
                                   "--epochs", self.preset["probe_epochs"], "--seeds", 3, "--json", state, "-q"))

    def report(self):
        import study_report  # beside this script

        study_report.write_report(self, self.out / "report")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", choices=sorted(PRESETS), default="small")
    p.add_argument("--out", default=str(ROOT / "study-output"), help="study folder (default: study-output/)")
    p.add_argument("--bin", default=os.environ.get("GALA_BIN", str(ROOT / "build" / "bin")),
                   help="folder of the gala tools (default: $GALA_BIN or build/bin)")
    p.add_argument("--seeds", type=int, default=3, help="training seeds per method (default 3)")
    p.add_argument("--steps", type=int, help="training steps (default: the preset's)")
    p.add_argument("--threads", type=int, default=2, help="torch threads per job (default 2)")
    p.add_argument("--data-seed", type=int, default=0, help="seed of the synthetic benchmark (default 0)")
    p.add_argument("--methods", help="comma-separated subset of " + ",".join(METHODS))
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="a gala-train setting for every trained method, after the preset's and the method's "
                   "(repeatable), e.g. --set model.latent_tokens=4")
    p.add_argument("--probe-group", default="xhand",
                   help="the motion probe runs on the groups whose name holds this (the paper's XHand split; "
                   "default xhand)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    args = p.parse_args()
    if args.seeds < 1:
        sys.exit("study: error: --seeds must be at least 1")
    for tool in ("gala-synth", "gala-convert", "gala-check", "gala-train", "gala-encode", "gala-probe",
                 "gala-retrieval", "gala-features"):
        if not (Path(args.bin) / tool).exists():
            sys.exit(f"study: error: {tool} is not in {args.bin} (build first: scripts/setup.sh; or pass --bin)")
    s = Study(args)
    s.synthesise()
    s.convert()
    s.train()
    s.encode()
    s.evaluate()
    s.report()
    s.say(f"report: {s.out / 'report' / 'report.md'}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
