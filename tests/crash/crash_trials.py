#!/usr/bin/python3
"""Crash and disk-fault trials for the gala tools (issue 9).

    crash_trials.py --tools-dir build/bin [--trials 20] [--which convert|train|disk|all]
                    [--concurrent-runs 3] [--seed S] [--work-dir DIR] [--keep]

convert  24 synthetic raw inputs (gripper and hand, 20-200 frames), --group-size 2,
         --max-shard-mib 1, -j 1: converted once, cleanly, as the reference. Then each way
         of running the batch once without a kill (one job; parts 0/2 and 1/2 one after
         the other, then merge; both parts at the same time, then merge), which also times
         it, and --concurrent-runs more runs of the two parts at the same time. Each trial
         runs the batch in one of the three ways, sends SIGKILL to whatever runs after a
         random delay spread over that way's measured duration (from the moment the output
         folder appears), reruns the same commands to completion, one after the other, and
         requires: every command exits 0, no *.tmp-* file is left, every file (shards,
         fragment manifests, manifest.json, shard.batch.json) is byte-identical to the
         reference, gala-check exits 0.
train    examples/train_tiny.yaml with checkpoint_every 3 and batch_size 8, 12 steps, one
         torch thread, on a small gala-make-example --images dataset: the uninterrupted
         run's log.jsonl is the reference loss trace (a second run must repeat it). Each
         trial kills a run (SIGKILL) at a random moment of its measured duration, resumes
         it with --resume from the newest checkpoint present (final.pt, else the highest
         step-N.pt; from scratch without one) to the same step count, and requires
         log.jsonl to hold steps 1..12 once each, in order, with the reference's losses.
         Checkpoints cut short must be refused by --resume; a partial checkpoint left by
         a kill is reported. Then the same run as 2 data-parallel processes (WORLD_SIZE=2,
         a rendezvous file): its losses must be those of one process with
         grad_accumulation 2, bit for bit; --dp-trials times both ranks are killed at a
         random moment (the last time rank 1 alone: rank 0 must then fail with a message)
         and resumed, and the log must hold the 2-process reference's losses.
disk     gala-convert (full at 3 MiB, at half the output, and with room for everything
         but manifest.json) and gala-make-example (1 and 3 MiB) write into a small tmpfs:
         non-zero exit, a message naming the disk problem ("No space left on device"),
         and gala-check must not pass the folder left behind. After growing the mount, the
         same gala-convert command must finish with the reference bytes. Needs root
         (mount); skipped otherwise.

Prints one line per trial and, last, 'N passed, M failed'. Exit 0 only if all passed,
1 if any failed, 77 if nothing failed but a section was skipped, 2 on usage errors.
Standard library only.
"""

import argparse
import hashlib
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time

SOURCE_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CMD_TIMEOUT = 120  # seconds, any single tool run


class Tally:
    def __init__(self):
        self.passed = 0
        self.failed = 0
        self.skipped = []
        self.notes = []

    def record(self, name, problems, detail=""):
        ok = not problems
        if ok:
            self.passed += 1
        else:
            self.failed += 1
        line = ("PASS " if ok else "FAIL ") + name
        if detail:
            line += ": " + detail
        print(line, flush=True)
        for p in problems:
            print("     - " + p, flush=True)
        return ok

    def note(self, text):
        self.notes.append(text)
        print("NOTE " + text, flush=True)


def run(cmd, **kw):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          timeout=CMD_TIMEOUT, **kw)


def tail(text, n=3):
    lines = [l for l in (text or "").strip().splitlines() if l.strip()]
    return " | ".join(lines[-n:])


def md5(path):
    h = hashlib.md5()
    with open(path, "rb") as f:
        while True:
            b = f.read(1 << 20)
            if not b:
                break
            h.update(b)
    return h.hexdigest()


def tree_hashes(folder):
    return {name: md5(os.path.join(folder, name)) for name in sorted(os.listdir(folder))
            if os.path.isfile(os.path.join(folder, name))}


def temporaries(folder):
    return sorted(n for n in os.listdir(folder) if ".tmp-" in n) if os.path.isdir(folder) else []


def rmtree(path):
    shutil.rmtree(path, ignore_errors=True)


# --------------------------------------------------------------------------- convert

class ConvertJob:
    """The commands of one way of converting the batch into `out`."""

    def __init__(self, tools, raw, out, mode):
        self.tools, self.raw, self.out, self.mode = tools, raw, out, mode

    def convert_cmd(self, part):
        cmd = [os.path.join(self.tools, "gala-convert"), "synthetic", os.path.join(self.raw, "*.txt"),
               "-o", self.out, "--group-size", "2", "--max-shard-mib", "1", "-j", "1", "-q"]
        if part is not None:
            cmd += ["--part", part]
        return cmd

    def merge_cmd(self):
        return [os.path.join(self.tools, "gala-convert"), "merge", self.out]

    def stages(self):
        """A list of stages; each stage is a list of commands run at the same time."""
        if self.mode == "single":
            return [[self.convert_cmd(None)]]
        if self.mode == "seq":
            return [[self.convert_cmd("0/2")], [self.convert_cmd("1/2")], [self.merge_cmd()]]
        return [[self.convert_cmd("0/2"), self.convert_cmd("1/2")], [self.merge_cmd()]]

    @staticmethod
    def label_of(cmd):
        if cmd[1] == "merge":
            return "merge"
        return "part " + cmd[cmd.index("--part") + 1] if "--part" in cmd else "single job"

    def execute(self, kill_at=None, one_at_a_time=False, stagger=0.0):
        """Runs the stages (each stage's commands at the same time unless `one_at_a_time`).
        With `kill_at` (seconds), SIGKILLs whatever runs at that moment and stops there.
        `stagger`: seconds between starting the commands of a stage.
        Returns problems (non-zero exits of commands not killed), the seconds until the output folder appeared,
        the seconds the whole run took, and what the kill hit (None: nothing)."""
        problems, hit = [], None
        start = time.monotonic()
        deadline = start + (kill_at if kill_at is not None else CMD_TIMEOUT)
        appeared = None
        stages = self.stages()
        if one_at_a_time:
            stages = [[c] for stage in stages for c in stage]
        for stage in stages:
            logs = [tempfile.TemporaryFile(mode="w+") for _ in stage]
            procs = []
            for c, log in zip(stage, logs):
                if procs and stagger:
                    time.sleep(stagger)
                procs.append(subprocess.Popen(c, stdout=log, stderr=log, text=True))
            while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
                if appeared is None and os.path.isdir(self.out):
                    appeared = time.monotonic() - start
                time.sleep(0.001)
            alive = [i for i, p in enumerate(procs) if p.poll() is None]
            for i in alive:
                procs[i].kill()  # SIGKILL
            for p in procs:
                p.wait()
            if alive:
                hit = ", ".join(self.label_of(stage[i]) for i in alive)
                if kill_at is None:
                    problems.append("%s still running after %d s" % (hit, CMD_TIMEOUT))
            for c, p, log in zip(stage, procs, logs):
                log.seek(0)
                err = log.read()
                log.close()
                if p.returncode != 0 and p.returncode != -9:
                    problems.append("gala-convert %s exited %d: %s" % (
                        c[1] if c[1] == "merge" else c[1] + " " + self.label_of(c), p.returncode, tail(err)))
            if hit:
                break
            if kill_at is not None and time.monotonic() >= deadline:
                hit = "between stages"
                break
        took = time.monotonic() - start
        return problems, (appeared if appeared is not None else took), took, hit


def convert_section(args, tally, rng, work):
    tools = args.tools_dir
    raw = os.path.join(work, "raw")
    os.makedirs(raw)
    for i in range(24):
        kind = "gripper" if i % 2 == 0 else "hand"
        with open(os.path.join(raw, "in-%02d.txt" % i), "w") as f:
            f.write("%s %d\n" % (kind, rng.randint(20, 200)))

    ref = os.path.join(work, "ref")
    job = ConvertJob(tools, raw, ref, "single")
    problems, _, _, _ = job.execute()
    r = run([os.path.join(tools, "gala-check"), "-q", ref])
    if r.returncode != 0:
        problems.append("gala-check on the reference exited %d: %s" % (r.returncode, tail(r.stdout + r.stderr)))
    if problems:
        tally.record("convert reference run", problems)
        return
    ref_hashes = tree_hashes(ref)
    size = sum(os.path.getsize(os.path.join(ref, n)) for n in ref_hashes)
    tally.record("convert reference run", [], "%d files, %.1f MB" % (len(ref_hashes), size / 1e6))

    def compare(out):
        problems = []
        left = temporaries(out)
        if left:
            problems.append("temporary files left: " + ", ".join(left))
        got = tree_hashes(out)
        missing = sorted(set(ref_hashes) - set(got))
        extra = sorted(set(got) - set(ref_hashes) - set(left))
        differ = sorted(n for n in ref_hashes if n in got and got[n] != ref_hashes[n])
        if missing:
            problems.append("missing vs reference: " + ", ".join(missing))
        if extra:
            problems.append("extra vs reference: " + ", ".join(extra))
        if differ:
            problems.append("bytes differ from reference: " + ", ".join(differ))
        r = run([os.path.join(tools, "gala-check"), "-q", out])
        if r.returncode != 0:
            problems.append("gala-check exited %d: %s" % (r.returncode, tail(r.stdout + r.stderr)))
        return problems

    # each way once, uninterrupted: it must match the reference; its wall time, from the
    # moment the output folder appears (before it, a kill leaves nothing), spreads the kills
    modes = ["single", "seq", "par"]
    window = {}
    for mode in modes:
        out = os.path.join(work, "clean-" + mode)
        job = ConvertJob(tools, raw, out, mode)
        problems, appeared, took, _ = job.execute()
        window[mode] = (appeared, took)
        if not problems:
            problems = compare(out)
        what = {"single": "one job", "seq": "parts 0/2, 1/2 one after the other, merge",
                "par": "parts 0/2 and 1/2 at the same time, merge"}[mode]
        tally.record("convert clean %-6s" % mode, problems,
                     "%s: %.2f s (output folder after %.2f s), byte-identical to the reference" % (what, took, appeared)
                     if not problems else what)
        rmtree(out)
    # the two --part jobs at the same time, a few more times (no kill): the documented way
    # of running a batch with GNU parallel or a job array
    # (part 1/2 starts a little after part 0/2, as jobs of a scheduler do)
    for k in range(args.concurrent_runs):
        out = os.path.join(work, "concurrent-%d" % k)
        stagger = rng.uniform(0.0, window["single"][1] - window["single"][0])
        problems, _, _, _ = ConvertJob(tools, raw, out, "par").execute(stagger=stagger)
        if not problems:
            problems = compare(out)
        tally.record("convert concurrent parts, run %d" % k, problems,
                     "part 1/2 started %.3f s after part 0/2%s" % (
                         stagger, ", byte-identical to the reference" if not problems else ""))
        rmtree(out)

    hit_work = 0
    for t in range(args.trials):
        mode = modes[t % len(modes)]
        out = os.path.join(work, "trial-%02d" % t)
        job = ConvertJob(tools, raw, out, mode)
        delay = rng.uniform(*window[mode])
        before, _, _, what = job.execute(kill_at=delay)
        if os.path.isdir(out):
            names = os.listdir(out)
            fragments = sum(n.endswith(".manifest.json") for n in names)
            temps = sum(".tmp-" in n for n in names)
            state = "%d shards, %d fragments, %d tmp, manifest %s" % (
                sum(n.endswith(".gshard") for n in names), fragments, temps,
                "yes" if "manifest.json" in names else "no")
            if fragments < 12 or temps or "manifest.json" not in names:
                hit_work += 1
        else:
            state = "no output folder yet"
        # the same commands again, one after the other (so the resume is not mixed up with
        # the concurrent-jobs trials above)
        problems, _, _, _ = job.execute(one_at_a_time=True)
        if not problems:
            problems = compare(out)
        # a command that exited on its own, with an error, before the kill
        problems = ["before the kill: " + p for p in before] + problems
        detail = "%-6s kill at %.3f s (%s; left %s), resumed" % (mode, delay, what or "run had finished", state)
        tally.record("convert trial %2d" % t, problems, detail)
        if not problems or not args.keep:
            rmtree(out)
    print("convert: %d of %d kills left an unfinished batch behind" %
          (hit_work, args.trials), flush=True)


# --------------------------------------------------------------------------- train

TRAIN_STEPS = 12
CHECKPOINT_EVERY = 3


def loss_trace(log_path):
    """[(step, loss)] in file order; unparsable lines are reported as (None, line)."""
    trace = []
    if not os.path.exists(log_path):
        return trace
    with open(log_path) as f:
        for line in f:
            try:
                j = json.loads(line)
                trace.append((j["step"], j["loss"]))
            except (ValueError, KeyError):
                trace.append((None, line.strip()[:40]))
    return trace


def newest_checkpoint(run_dir):
    ck = os.path.join(run_dir, "checkpoints")
    if not os.path.isdir(ck):
        return None, 0
    if os.path.exists(os.path.join(ck, "final.pt")):
        return os.path.join(ck, "final.pt"), TRAIN_STEPS
    best = None, 0
    for name in os.listdir(ck):
        m = re.fullmatch(r"step-(\d+)\.pt", name)
        if m and int(m.group(1)) > best[1]:
            best = os.path.join(ck, name), int(m.group(1))
    return best


def describe_steps(steps):
    """[1,2,3,5,6] -> '1-3,5-6'"""
    out, i = [], 0
    steps = sorted(steps)
    while i < len(steps):
        j = i
        while j + 1 < len(steps) and steps[j + 1] == steps[j] + 1:
            j += 1
        out.append(str(steps[i]) if i == j else "%d-%d" % (steps[i], steps[j]))
        i = j + 1
    return ",".join(out)


def train_section(args, tally, rng, work):
    tools = args.tools_dir
    trainer = os.path.join(tools, "gala-train")
    if not os.path.exists(trainer):
        tally.skipped.append("train (no gala-train in %s)" % tools)
        print("SKIP train: %s not built" % trainer, flush=True)
        return
    ds = os.path.join(work, "dataset")
    r = run([os.path.join(tools, "gala-make-example"), ds, "--grippers", "2", "--hands", "2", "--frames", "30",
             "--images"])
    if r.returncode != 0:
        tally.record("train dataset", ["gala-make-example exited %d: %s" % (r.returncode, tail(r.stderr))])
        return
    with open(os.path.join(SOURCE_DIR, "examples", "train_tiny.yaml")) as f:
        text = f.read()
    config_text, n1 = re.subn(r"checkpoint_every:\s*\d+", "checkpoint_every: %d" % CHECKPOINT_EVERY, text)
    config_text, n2 = re.subn(r"batch_size:\s*\d+", "batch_size: 8", config_text)
    if n1 != 1 or n2 != 1:
        tally.record("train config", ["examples/train_tiny.yaml has no single train.checkpoint_every/batch_size"])
        return
    config = os.path.join(work, "train_tiny_crash.yaml")
    with open(config, "w") as f:
        f.write("# examples/train_tiny.yaml with checkpoint_every %d and batch_size 8 (crash_trials.py)\n"
                % CHECKPOINT_EVERY + config_text)

    def cmd(run_dir, resume=None):
        c = [trainer, config, "--dataset", ds, "--output", run_dir, "--steps", str(TRAIN_STEPS), "--threads", "1", "-q"]
        return c + (["--resume", resume] if resume else [])

    ref_dir = os.path.join(work, "run-ref")
    t0 = time.monotonic()
    r = run(cmd(ref_dir))
    duration = time.monotonic() - t0
    ref = loss_trace(os.path.join(ref_dir, "log.jsonl"))
    problems = []
    if r.returncode != 0:
        problems.append("gala-train exited %d: %s" % (r.returncode, tail(r.stderr)))
    elif [s for s, _ in ref] != list(range(1, TRAIN_STEPS + 1)):
        problems.append("reference log steps are %s" % [s for s, _ in ref])
    if not tally.record("train reference run", problems, "%d steps in %.2f s" % (TRAIN_STEPS, duration)
                        if not problems else ""):
        return
    ref_loss = dict(ref)
    # once more: the same losses bit for bit (else no resume can match), and a second timing
    # (the shorter one spreads the kills: a busy machine makes single timings noisy)
    again_dir = os.path.join(work, "run-again")
    t0 = time.monotonic()
    r = run(cmd(again_dir))
    duration = min(duration, time.monotonic() - t0)
    again = loss_trace(os.path.join(again_dir, "log.jsonl"))
    problems = []
    if r.returncode != 0:
        problems.append("gala-train exited %d: %s" % (r.returncode, tail(r.stderr)))
    elif again != ref:
        problems.append("a second uninterrupted run logs other losses: steps %s" % describe_steps(
            [s for s, l in again if ref_loss.get(s) != l]))
    tally.record("train repeat run", problems, "identical loss trace" if not problems else "")
    rmtree(again_dir)

    # a checkpoint cut short must be refused, not loaded silently
    good = os.path.join(ref_dir, "checkpoints", "step-%08d.pt" % (2 * CHECKPOINT_EVERY))
    full = os.path.getsize(good)
    for keep in (full // 2, full - 1):
        bad = os.path.join(work, "truncated.pt")
        with open(good, "rb") as src, open(bad, "wb") as dst:
            dst.write(src.read(keep))
        out = os.path.join(work, "run-truncated")
        r = run(cmd(out, bad))
        problems = []
        if r.returncode == 0:
            problems.append("--resume accepted a checkpoint cut to %d of %d bytes" % (keep, full))
        elif "checkpoint" not in r.stderr:
            problems.append("refused, but the message does not name the checkpoint: " + tail(r.stderr))
        tally.record("train truncated checkpoint (%d of %d bytes)" % (keep, full), problems,
                     "refused: " + tail(r.stderr, 1) if not problems else "")
        rmtree(out)

    for t in range(args.trials):
        run_dir = os.path.join(work, "run-%02d" % t)
        delay = rng.uniform(0.0, duration)
        p = subprocess.Popen(cmd(run_dir), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            p.wait(timeout=delay)
            killed = False
        except subprocess.TimeoutExpired:
            p.kill()  # SIGKILL
            p.wait()
            killed = True
        ck_dir = os.path.join(run_dir, "checkpoints")
        partial = temporaries(ck_dir)
        logged = [s for s, _ in loss_trace(os.path.join(run_dir, "log.jsonl")) if s is not None]
        resume, from_step = newest_checkpoint(run_dir)
        problems = []
        r = run(cmd(run_dir, resume))
        if r.returncode != 0:
            problems.append("resumed gala-train exited %d: %s" % (r.returncode, tail(r.stderr)))
        trace = loss_trace(os.path.join(run_dir, "log.jsonl"))
        steps = [s for s, _ in trace]
        if steps != list(range(1, TRAIN_STEPS + 1)):
            missing = sorted(set(range(1, TRAIN_STEPS + 1)) - set(s for s in steps if s is not None))
            dup = sorted(set(s for s in steps if s is not None and steps.count(s) > 1))
            why = []
            if missing:
                why.append("missing steps %s" % describe_steps(missing))
            if dup:
                why.append("repeated steps %s" % describe_steps(dup))
            if None in steps:
                why.append("%d unparsable lines" % steps.count(None))
            problems.append("log steps after resume: %s (%s)" % (describe_steps([s for s in steps if s]) or "none",
                                                                  "; ".join(why) or "out of order"))
        wrong = [s for s, loss in trace if s in ref_loss and loss != ref_loss[s]]
        if problems and not wrong and trace:
            problems[-1] += "; the losses of the steps it holds equal the reference"
        if wrong:
            problems.append("loss differs from the reference at steps %s (first: %r vs %r)" % (
                describe_steps(wrong), dict(trace)[wrong[0]], ref_loss[wrong[0]]))
        detail = "kill at %.3f s%s; log held steps %s at the kill; resumed from %s" % (
            delay, "" if killed else " (run had finished)", describe_steps(logged) or "none",
            ("step %d (%s)" % (from_step, os.path.basename(resume))) if resume else "scratch")
        if partial:
            detail += "; partial checkpoint left: " + ", ".join(partial)
            # what --resume makes of it, given by hand (it is never at a final name)
            seen = []
            for name in partial:
                path = os.path.join(ck_dir, name)
                if not os.path.exists(path):
                    continue
                scratch = os.path.join(work, "run-partial")
                r = run(cmd(scratch, path))
                seen.append("%s (%d bytes): --resume %s" % (
                    name, os.path.getsize(path),
                    "accepted it (exit 0)" if r.returncode == 0 else "refused it: " + tail(r.stderr, 1)))
                rmtree(scratch)
            tally.note("train trial %d: the kill left a checkpoint temporary, never at a final name so not "
                       "picked; %s after the resumed run; %s" % (
                           t, "still there" if temporaries(ck_dir) else "removed",
                           "; ".join(seen) or "gone"))
        tally.record("train trial %2d" % t, problems, detail)
        if not problems or not args.keep:
            rmtree(run_dir)

    dp_trials(args, tally, rng, work, cmd)


def dp_trials(args, tally, rng, work, cmd):
    """The same run as 2 data-parallel processes (file rendezvous): killed and resumed."""
    stores = iter(range(1 << 30))

    def launch(run_dir, resume=None, kill_at=None, kill_ranks=(0, 1), kill_after_step=None):
        # a fresh rendezvous file per launch (a killed job's file must not be reused)
        store = os.path.join(work, "store-%d" % next(stores))
        procs, logs = [], []
        for rank in (0, 1):
            env = dict(os.environ, WORLD_SIZE="2", RANK=str(rank), GALA_DIST_FILE=store, GALA_DIST_TIMEOUT_S="60")
            log = tempfile.TemporaryFile(mode="w+")
            procs.append(subprocess.Popen(cmd(run_dir, resume), env=env, stdout=log, stderr=subprocess.STDOUT))
            logs.append(log)
        killed = False
        if kill_after_step is not None:  # once rank 0 has logged that step
            log_path = os.path.join(run_dir, "log.jsonl")
            while (any(p.poll() is None for p in procs) and
                   sum(1 for s, _ in loss_trace(log_path) if s is not None) < kill_after_step):
                time.sleep(0.005)
            kill_at = 0.0
        if kill_at is not None:
            deadline = time.monotonic() + kill_at
            while time.monotonic() < deadline and any(p.poll() is None for p in procs):
                time.sleep(0.005)
            for rank in kill_ranks:
                if procs[rank].poll() is None:
                    procs[rank].kill()  # SIGKILL
                    killed = True
        t0 = time.monotonic()
        codes = [p.wait(timeout=300) for p in procs]
        waited = time.monotonic() - t0
        outs = []
        for log in logs:
            log.seek(0)
            outs.append(log.read())
            log.close()
        return codes, outs, killed, waited

    ref_dir = os.path.join(work, "dp-ref")
    t0 = time.monotonic()
    codes, outs, _, _ = launch(ref_dir)
    duration = time.monotonic() - t0
    ref = loss_trace(os.path.join(ref_dir, "log.jsonl"))
    problems = ["rank %d exited %d: %s" % (r, c, tail(outs[r])) for r, c in enumerate(codes) if c != 0]
    if not problems and [s for s, _ in ref] != list(range(1, TRAIN_STEPS + 1)):
        problems.append("2-process log steps are %s" % [s for s, _ in ref])
    # rank r takes pairs [4r, 4r + 4) of each step's 8: one process in 2 micro-batches
    # takes the same halves, so its losses are the same bit for bit
    acc_dir = os.path.join(work, "dp-accumulated")
    r = run(cmd(acc_dir) + ["--set", "train.grad_accumulation=2"])
    acc = loss_trace(os.path.join(acc_dir, "log.jsonl"))
    if not problems and (r.returncode != 0 or acc != ref):
        problems.append("one process with grad_accumulation 2 logs other losses than 2 processes (exit %d): "
                        "steps %s" % (r.returncode, describe_steps([s for (s, a), (_, b) in zip(acc, ref) if a != b])))
    rmtree(acc_dir)
    if not tally.record("train 2-process reference run", problems,
                        "%d steps in %.2f s, the losses of 1 process in 2 micro-batches" % (TRAIN_STEPS, duration)
                        if not problems else ""):
        return
    ref_loss = dict(ref)
    for t in range(args.dp_trials):
        run_dir = os.path.join(work, "dp-%02d" % t)
        # the last trial kills rank 1 alone, once training runs: rank 0 must fail soon, not
        # wait for ever (a rank lost at the rendezvous is waited for up to the timeout)
        alone = t == args.dp_trials - 1
        delay = rng.uniform(0.0, duration)
        if alone:
            after = rng.randint(1, TRAIN_STEPS - 2)
            codes, outs, killed, waited = launch(run_dir, kill_ranks=(1,), kill_after_step=after)
        else:
            codes, outs, killed, waited = launch(run_dir, kill_at=delay)
        problems = []
        survivor = ""
        if alone and killed:
            finished = os.path.exists(os.path.join(run_dir, "checkpoints", "final.pt"))
            if codes[0] == 0 and not finished:
                problems.append("rank 0 exited 0 after rank 1 was killed")
            elif codes[0] != 0 and "distributed" not in outs[0]:
                problems.append("rank 0's message does not say the job failed: " + tail(outs[0]))
            survivor = "; rank 0 exited %d %.1f s after the kill: %s" % (codes[0], waited, tail(outs[0], 1)[:160])
        logged = [s for s, _ in loss_trace(os.path.join(run_dir, "log.jsonl")) if s is not None]
        resume, from_step = newest_checkpoint(run_dir)
        codes, outs, _, _ = launch(run_dir, resume)
        problems += ["resumed rank %d exited %d: %s" % (r, c, tail(outs[r])) for r, c in enumerate(codes) if c != 0]
        trace = loss_trace(os.path.join(run_dir, "log.jsonl"))
        if [s for s, _ in trace] != list(range(1, TRAIN_STEPS + 1)):
            problems.append("log steps after resume: %s" % describe_steps([s for s, _ in trace if s]))
        wrong = [s for s, loss in trace if s in ref_loss and loss != ref_loss[s]]
        if wrong:
            problems.append("loss differs from the 2-process reference at steps %s" % describe_steps(wrong))
        detail = "%s%s; log held steps %s; resumed from %s" % (
            "rank 1 alone killed after step %d" % after if alone else "both ranks killed at %.3f s" % delay,
            "" if killed else " (run had finished)", describe_steps(logged) or "none",
            ("step %d (%s)" % (from_step, os.path.basename(resume))) if resume else "scratch")
        detail += survivor
        tally.record("train 2-process trial %d" % t, problems, detail)
        if not problems or not args.keep:
            rmtree(run_dir)


# --------------------------------------------------------------------------- disk

def page_round(n):
    return (n + 4095) // 4096 * 4096


def disk_section(args, tally, rng, work):
    tools = args.tools_dir
    mnt = os.path.join(work, "mnt")
    os.makedirs(mnt)
    r = run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", mnt]) if shutil.which("mount") else None
    if r is None or r.returncode != 0:
        msg = "mount -t tmpfs not permitted (%s)" % (tail(r.stderr) if r else "no mount command")
        tally.skipped.append("disk: " + msg)
        print("SKIP disk: " + msg + "; run as root to test full disks", flush=True)
        return
    try:
        raw = os.path.join(work, "raw-disk")
        os.makedirs(raw)
        for i in range(12):
            with open(os.path.join(raw, "d-%02d.txt" % i), "w") as f:
                f.write("%s %d\n" % ("gripper" if i % 2 == 0 else "hand", 40 + 5 * i))

        def convert(out):
            return run([os.path.join(tools, "gala-convert"), "synthetic", os.path.join(raw, "*.txt"), "-o", out,
                        "--group-size", "2", "-q"])

        ref = os.path.join(work, "disk-ref")
        r = convert(ref)
        if r.returncode != 0:
            tally.record("disk reference run", ["gala-convert exited %d: %s" % (r.returncode, tail(r.stderr))])
            return
        ref_hashes = tree_hashes(ref)
        pages = {n: page_round(os.path.getsize(os.path.join(ref, n))) for n in ref_hashes}
        total = sum(pages.values())
        # where the disk fills: 3 MiB (within the first shards), half way, and with every
        # shard and fragment manifest in place but no room for manifest.json
        sizes = [("3 MiB", 3 << 20), ("half the output", total // 2 // 4096 * 4096),
                 ("all but manifest.json", total - pages["manifest.json"] + 4096)]

        def check_overflow(name, r, out, tool):
            problems = []
            msg = (r.stdout + r.stderr).lower()
            if r.returncode == 0:
                problems.append("%s exited 0 on a full disk" % tool)
            if "no space left on device" not in msg and "disk full" not in msg and "enospc" not in msg:
                problems.append("no message names the disk problem: " + tail(r.stderr))
            c = run([os.path.join(tools, "gala-check"), "-q", out])
            if c.returncode == 0:
                problems.append("gala-check exited 0 on the folder left behind: %s" % tail(c.stdout))
            left = temporaries(out)
            detail = "%s exit %d, '%s', gala-check exit %d%s" % (
                tool, r.returncode, tail(r.stderr, 1)[:110], c.returncode,
                (", temporaries left: " + ", ".join(left)) if left else "")
            return problems, detail, left

        for label, size in sizes:
            run(["umount", mnt])
            run(["mount", "-t", "tmpfs", "-o", "size=%d" % size, "tmpfs", mnt])
            out = os.path.join(mnt, "out")
            r = convert(out)
            problems, detail, left = check_overflow(label, r, out, "gala-convert")
            tally.record("disk convert full at %s (%d KiB of %d)" % (label, size // 1024, total // 1024), problems, detail)
            # room again: the same command resumes and gives the reference bytes
            run(["mount", "-o", "remount,size=%d" % (total + (8 << 20)), mnt])
            r = convert(out)
            problems = []
            if r.returncode != 0:
                problems.append("rerun after freeing space exited %d: %s" % (r.returncode, tail(r.stderr)))
            else:
                got = tree_hashes(out)
                if temporaries(out):
                    problems.append("temporaries left after the rerun: " + ", ".join(temporaries(out)))
                if got != ref_hashes:
                    problems.append("rerun differs from the reference: " +
                                    ", ".join(sorted(n for n in set(got) | set(ref_hashes)
                                                     if got.get(n) != ref_hashes.get(n))))
                c = run([os.path.join(tools, "gala-check"), "-q", out])
                if c.returncode != 0:
                    problems.append("gala-check after the rerun exited %d" % c.returncode)
            tally.record("disk convert rerun with room (after %s)" % label, problems,
                         "byte-identical to the reference, gala-check 0" if not problems else "")

        make = os.path.join(tools, "gala-make-example")
        for label, size in [("1 MiB", 1 << 20), ("3 MiB", 3 << 20)]:
            run(["umount", mnt])
            run(["mount", "-t", "tmpfs", "-o", "size=%d" % size, "tmpfs", mnt])
            out = os.path.join(mnt, "example")
            r = run([make, out, "--grippers", "6", "--hands", "6", "--frames", "40", "--images"])
            problems, detail, left = check_overflow(label, r, out, "gala-make-example")
            tally.record("disk make-example full at %s" % label, problems, detail)
    finally:
        for _ in range(5):
            if not os.path.ismount(mnt):
                break
            run(["umount", mnt])


# --------------------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tools-dir", required=True, help="folder holding gala-convert, gala-check, gala-train, ...")
    ap.add_argument("--trials", type=int, default=20, help="kill trials per section (default 20)")
    ap.add_argument("--dp-trials", type=int, default=5,
                    help="kill trials of the 2-process (data-parallel) training run (default 5)")
    ap.add_argument("--which", choices=["convert", "train", "disk", "all"], default="all")
    ap.add_argument("--concurrent-runs", type=int, default=3,
                    help="extra uninterrupted runs of the two --part jobs at the same time (default 3)")
    ap.add_argument("--seed", type=int, default=9, help="seed of the kill delays and inputs")
    ap.add_argument("--work-dir", help="scratch folder (default: a new one in /dev/shm or $TMPDIR)")
    ap.add_argument("--keep", action="store_true", help="keep the scratch folder and failed trials")
    args = ap.parse_args()
    args.tools_dir = os.path.abspath(args.tools_dir)
    for tool in ("gala-convert", "gala-check", "gala-make-example"):
        if not os.access(os.path.join(args.tools_dir, tool), os.X_OK):
            print("error: %s not found in %s" % (tool, args.tools_dir), file=sys.stderr)
            return 2

    base = args.work_dir or ("/dev/shm" if os.access("/dev/shm", os.W_OK) else None)
    work = tempfile.mkdtemp(prefix="gala-crash-", dir=base)
    tally = Tally()
    started = time.monotonic()
    sections = {"convert": convert_section, "train": train_section, "disk": disk_section}
    try:
        for name, fn in sections.items():
            if args.which in (name, "all"):
                t0 = time.monotonic()
                sub = os.path.join(work, name)
                os.makedirs(sub)
                try:
                    fn(args, tally, random.Random("%d-%s" % (args.seed, name)), sub)
                except (OSError, subprocess.SubprocessError) as e:  # a tool missing or hung
                    tally.record("%s section" % name, ["aborted: %s: %s" % (type(e).__name__, e)])
                print("%s: %.1f s" % (name, time.monotonic() - t0), flush=True)
    finally:
        if args.keep:
            print("scratch kept in " + work)
        else:
            rmtree(work)
    print("total: %.1f s" % (time.monotonic() - started))
    for s in tally.skipped:
        print("skipped: " + s)
    print("%d passed, %d failed" % (tally.passed, tally.failed))
    if tally.failed:
        return 1
    return 77 if tally.skipped else 0


if __name__ == "__main__":
    sys.exit(main())
