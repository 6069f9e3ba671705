#!/usr/bin/python3
"""scripts/study.py end to end on a tiny setting (2 seeds, a few steps): every stage runs
on the real tools, the report holds Tables I and II with a mean ± std for each method, a
second run redoes nothing, and a changed --steps redoes training but not the data.
Also the report's arithmetic on hand-made numbers. Exit 0 pass, 1 fail."""
import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import study_report  # noqa: E402

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what, file=sys.stderr)


def run(bin_dir, out, *extra):
    cmd = [sys.executable, str(ROOT / "scripts" / "study.py"), "--bin", str(bin_dir), "--out", str(out),
           "--preset", "small", "--seeds", "2", "--methods", "gala,gala_no_uemr,native", "--threads", "1", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        print(r.stdout, r.stderr, file=sys.stderr)
        sys.exit(f"study.py failed with exit {r.returncode}")
    return r.stderr


def report_arithmetic():
    # mean ± sample std: values 1, 2, 3 → 2.00 ± 1.00; one value → std 0; scaled by 100
    check(study_report._cell([1.0, 2.0, 3.0]) == "2.00 ± 1.00", "mean ± std of 1, 2, 3")
    check(study_report._cell([0.5]) == "0.50 ± 0.00", "one seed has std 0")
    check(study_report._cell([0.25, 0.75], 100) == "50.00 ± 35.36", "percent scaling")
    check(study_report._cell([None, None]) == "—", "no values")
    rows = {"gala": {"label": "GALA", "probe": [{"finger_deg": 5.0}, {"finger_deg": 7.0}]},
            "gala_no_pc": {"label": "GALA w/o PC", "probe": [{"finger_deg": 10.0}, {"finger_deg": 14.0}]}}
    lines = study_report._ranking(rows, lambda r: [x["finger_deg"] for x in r["probe"]], "lower", "finger")
    check(len(lines) == 1 and "ahead by 6.00" in lines[0] and "within" not in lines[0], f"ranking line: {lines}")


def retrieval_names():
    # one embodiment per hand model: sides and the arm mount are dropped
    import study
    names = {n: study.retrieval_embodiment(n) for n in
             ("xhand_left", "xhand_right", "xhand_right_arm", "fourier_hand_right", "robotiq_2f85", "mano")}
    check(names == {"xhand_left": "xhand", "xhand_right": "xhand", "xhand_right_arm": "xhand",
                    "fourier_hand_right": "fourier_hand", "robotiq_2f85": "robotiq_2f85", "mano": "mano"},
          f"retrieval embodiments: {names}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--tools-dir", required=True)
    args = p.parse_args()
    report_arithmetic()
    retrieval_names()
    out = Path(tempfile.mkdtemp(prefix="gala_study_"))
    try:
        run(args.tools_dir, out, "--steps", "3")
        report = (out / "report" / "report.md").read_text()
        results = json.loads((out / "report" / "results.json").read_text())
        for label in ("GALA", "GALA w/o UEMR", "Native kinematics", "State only"):
            rows = [ln for ln in report.splitlines() if ln.startswith(f"| {label}")]
            check(rows, f"Table I has a row for {label}")
            if rows:
                check(re.search(r"\| \d+\.\d\d ± \d+\.\d\d \|", rows[0]), f"{label}: a mean ± std cell: {rows[0]}")
        check(len(results["gala"]["probe"]) == 2, "GALA probed for both seeds")
        check(all(r and 0 <= r["mean_ap"] <= 1 for r in results["gala"]["retrieval"]["all"]), "GALA retrieval, full track")
        native = results["native"]["retrieval"]
        check(native["robot-only"][0] is not None, "native baseline on the robot-only track")
        check("Robot-only track" in report and "Full human–robot track" in report, "both tracks")
        for png in ("training.png", "probe.png", "retrieval-gala.png"):
            check((out / "report" / png).stat().st_size > 1000, f"{png} written")
        # the human episodes are on the full track only
        full = results["gala"]["retrieval"]["all"][0]["pairs"]
        robot = results["gala"]["retrieval"]["robot-only"][0]["pairs"]
        check(len(robot) < len(full), f"robot-only has fewer directed pairs ({len(robot)} vs {len(full)})")
        # the arm-mounted XHand is converted, probed with the other XHand groups and retrieved as `xhand`
        retrieval = [json.loads(ln) for ln in (out / "annotations-retrieval.jsonl").read_text().splitlines() if ln]
        arm = [a for a in retrieval if a["episode"].startswith("xhand_right_arm-")]
        check(arm and all(a["embodiment"] == "xhand" for a in arm), "arm-mounted XHand transitions retrieved as xhand")
        check(not any(a["embodiment"].endswith(("_left", "_right", "_arm")) for a in retrieval),
              "no side or mount suffix left in the retrieval embodiments")
        probe = json.loads((out / "data" / "probe" / "manifest.json").read_text())
        check("xhand_right_arm" in json.dumps(probe), "the probe data holds the arm-mounted XHand")
        # resumption: nothing is redone
        again = run(args.tools_dir, out, "--steps", "3")
        ran = [ln for ln in again.splitlines() if ln.endswith(" ...")]
        check(not ran, f"a second run redoes nothing, it ran: {ran}")
        # a changed step count retrains, and does not touch the data
        third = run(args.tools_dir, out, "--steps", "4")
        ran = [ln.split("] ", 1)[1] for ln in third.splitlines() if ln.endswith(" ...")]
        check(any(r.startswith("train gala seed 0") for r in ran), f"--steps 4 retrains: {ran}")
        check(not any(r.startswith(("synthesise", "convert", "combine")) for r in ran), f"data kept: {ran}")
        # a setting for every method retrains, and everything that reads the models follows
        fourth = run(args.tools_dir, out, "--steps", "4", "--set", "model.codebook_size=16")
        ran = [ln.split("] ", 1)[1] for ln in fourth.splitlines() if ln.endswith(" ...")]
        for stage in ("train gala seed 0", "train gala_no_uemr seed 1", "encode gala seed 0", "probe gala seed 1",
                      "retrieve gala_no_uemr seed 0"):
            check(any(r.startswith(stage) for r in ran), f"--set redoes '{stage}': {ran}")
        check(not any(r.startswith(("convert", "native features", "probe native", "probe state only")) for r in ran),
              f"--set keeps the data and what reads no model: {ran}")
        check("`model.codebook_size=16`" in (out / "report" / "report.md").read_text(), "the report names the setting")
    finally:
        shutil.rmtree(out, ignore_errors=True)
    print("study: %d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
