"""The study's report: Markdown tables laid out as the paper's Tables I and II (mean ± std
over training seeds) and PNG plots, from the files the stages wrote (scripts/study.py)."""
import json
import statistics
from pathlib import Path


def _mean_std(values):
    values = [v for v in values if v is not None]
    if not values:
        return None, None
    return statistics.mean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def _cell(values, scale=1.0, digits=2):
    m, s = _mean_std(values)
    if m is None:
        return "—"
    return f"{m * scale:.{digits}f} ± {s * scale:.{digits}f}"


def _read_json(path):
    path = Path(path)
    return json.loads(path.read_text()) if path.exists() else None


def _log(run):
    path = Path(run) / "log.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def collect(study):
    """Per method: probe means per seed, retrieval reports per track and seed, training logs."""
    from study import METHODS

    rows = {}
    for m in study.active_methods():
        seeds = study.seeds_of(m)
        runs = [study.run_dir(m, s) for s in seeds]
        rows[m] = {
            "label": METHODS[m]["label"],
            "probe": [(_read_json(r / "probe.json") or {}).get("mean", {}) for r in runs],
            "retrieval": {t: [_read_json(r / f"retrieval-{t}.json") for r in runs]
                          for t in (("robot-only",) if METHODS[m].get("native") else ("all", "robot-only"))},
            "logs": [_log(r) for r in runs],
            "seeds": seeds,
        }
    state = _read_json(study.out / "runs" / "state_only" / "probe.json")
    rows["state_only"] = {"label": "State only (probe floor)", "probe": [state["mean"]] if state else [],
                          "retrieval": {}, "logs": [], "seeds": [0]}
    # no input at all: the training split's mean motion (every probe reports it)
    rows["train_mean"] = {"label": "Training mean (no input)",
                          "probe": [state["baseline_train_mean"]] if state else [], "retrieval": {}, "logs": [],
                          "seeds": [0]}
    return rows


def _has_motion(rows, key):
    """False when the probe data has no such motion (joint logs without wrist poses): the
    training mean then predicts it exactly and the error is 0 for every method."""
    base = rows.get("train_mean", {}).get("probe") or [{}]
    v = base[0].get(key)
    return v is None or v > 0


def table_probe(rows):
    out = ["| Method | Position error (cm) ↓ | Rotation error (°) ↓ | Finger error (°) ↓ | seeds |",
           "|---|---|---|---|---|"]
    keys = ("position_cm", "rotation_deg", "finger_deg")
    for m, r in rows.items():
        p = r["probe"]
        cells = [_cell([x.get(k) for x in p]) if _has_motion(rows, k) else "n/a (no such motion)" for k in keys]
        out.append(f"| {r['label']} | " + " | ".join(cells) + f" | {len(p)} |")
    return "\n".join(out)


def table_retrieval(rows, track):
    out = ["| Method | R@1 (%) ↑ | P@5 (%) ↑ | mAP (%) ↑ | seeds |", "|---|---|---|---|---|"]
    for m, r in rows.items():
        reps = [x for x in r["retrieval"].get(track, []) if x]
        if not reps:
            continue
        out.append(f"| {r['label']} | {_cell([x['recall_at_1'] for x in reps], 100)} | "
                   f"{_cell([x['precision_at_k'] for x in reps], 100)} | {_cell([x['mean_ap'] for x in reps], 100)} | "
                   f"{len(reps)} |")
    return "\n".join(out)


def _plots(rows, folder):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    trained = {m: r for m, r in rows.items() if any(r["logs"])}
    # training curves and codebook usage, every seed thin, mean thick
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, (m, r) in enumerate(trained.items()):
        color = f"C{i}"
        for key, ax in (("loss", axes[0]), ("codebook_usage", axes[1])):
            curves = [[(e["step"], e[key]) for e in log if key in e] for log in r["logs"]]
            curves = [c for c in curves if c]
            for c in curves:
                ax.plot([s for s, _ in c], [v for _, v in c], color=color, alpha=0.25, linewidth=0.8)
            if curves:
                n = min(len(c) for c in curves)
                ax.plot([curves[0][k][0] for k in range(n)],
                        [statistics.mean(c[k][1] for c in curves) for k in range(n)], color=color,
                        label=r["label"], linewidth=1.8)
    axes[0].set(title="training loss", xlabel="step", ylabel="loss")
    axes[0].set_yscale("log")
    axes[1].set(title="geometric codebook usage", xlabel="step", ylabel="share of codes used")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "training.png", dpi=110)
    plt.close(fig)
    written.append("training.png")

    # probe errors per method
    metrics = (("position_cm", "position (cm)"), ("rotation_deg", "rotation (°)"), ("finger_deg", "finger (°)"))
    metrics = [m for m in metrics if _has_motion(rows, m[0])] or list(metrics[2:])
    fig, axes = plt.subplots(1, len(metrics), figsize=(4 * len(metrics) + 1, 3.8), squeeze=False)
    axes = axes[0]
    labels = [r["label"] for r in rows.values()]
    for ax, (key, title) in zip(axes, metrics):
        stats = [_mean_std([x.get(key) for x in r["probe"]]) for r in rows.values()]
        ax.bar(range(len(labels)), [s[0] or 0 for s in stats], yerr=[s[1] or 0 for s in stats],
               color=[f"C{i}" for i in range(len(labels))], capsize=3)
        ax.set_xticks(range(len(labels)), labels, rotation=35, ha="right", fontsize=8)
        ax.set_title(f"probe error, {title}")
    fig.tight_layout()
    fig.savefig(folder / "probe.png", dpi=110)
    plt.close(fig)
    written.append("probe.png")

    # retrieval mAP per directed embodiment pair, full track, first seed
    for m, r in rows.items():
        reps = [x for x in r["retrieval"].get("all", []) if x]
        if not reps:
            continue
        names = sorted({p["query"] for p in reps[0]["pairs"]} | {p["gallery"] for p in reps[0]["pairs"]})
        grid = [[float("nan")] * len(names) for _ in names]
        for p in reps[0]["pairs"]:
            vals = [next((q["mean_ap"] for q in rep["pairs"] if q["query"] == p["query"] and
                          q["gallery"] == p["gallery"]), None) for rep in reps]
            grid[names.index(p["query"])][names.index(p["gallery"])] = 100 * statistics.mean(
                v for v in vals if v is not None)
        fig, ax = plt.subplots(figsize=(1.2 * len(names) + 2.5, 1.0 * len(names) + 1.8))
        im = ax.imshow(grid, vmin=0, vmax=100, cmap="viridis")
        ax.set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize=8)
        ax.set_yticks(range(len(names)), names, fontsize=8)
        ax.set(xlabel="gallery embodiment", ylabel="query embodiment", title=f"{r['label']}: mAP (%)")
        for i in range(len(names)):
            for j in range(len(names)):
                if grid[i][j] == grid[i][j]:
                    ax.text(j, i, f"{grid[i][j]:.0f}", ha="center", va="center", color="w", fontsize=8)
        fig.colorbar(im, ax=ax, fraction=0.046)
        fig.tight_layout()
        name = f"retrieval-{m}.png"
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        written.append(name)
    return written


def _ranking(rows, key_fn, better, what):
    """One sentence per ablation: where GALA stands against it, with the margin."""
    if "gala" not in rows:
        return []
    g, gs = _mean_std(key_fn(rows["gala"]))
    if g is None:
        return []
    lines = []
    for m, r in rows.items():
        if m in ("gala", "state_only", "train_mean"):
            continue
        v, vs = _mean_std(key_fn(r))
        if v is None:
            continue
        ahead = g < v if better == "lower" else g > v
        lines.append(f"- {what}: GALA {g:.2f} ± {gs:.2f} vs {r['label']} {v:.2f} ± {vs:.2f}: GALA is "
                     f"{'ahead' if ahead else 'not ahead'} by {abs(g - v):.2f}"
                     f"{' (within one std)' if abs(g - v) <= max(gs, vs) else ''}.")
    return lines


def write_report(study, folder):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = collect(study)
    plots = _plots(rows, folder)
    doc = study.plan_doc
    lines = [
        f"# GALA study: preset `{study.args.preset}`",
        "",
        f"Benchmark: gala-synth seed {study.args.data_seed}, "
        + ", ".join(f"{g['output']} ({len(g.get('episodes', []))} episodes)" for g in doc["groups"])
        + ". Training: configs/paper.yaml with the preset's settings"
        + "".join(f", `{x}`" for x in (study.args.set or []))
        + f", {study.steps} steps, seeds "
        f"{', '.join(map(str, study.seeds))}. Probe: `{study.args.probe_group}` episodes, horizon "
        f"{study.horizon} frames, 3 MLP seeds per model, held-out test episodes. Retrieval: annotated "
        f"{', '.join(RETRIEVAL_LABELS_TEXT)} transitions, strictly across embodiments, macro-averaged over "
        "classes then directed embodiment pairs. Values are mean ± std over training seeds.",
        "",
        "## Table I: fine-grained motion probe (State+Image+Hand; GALA w/o PC: State+Image)",
        "",
        table_probe(rows),
        "",
        "## Table II: cross-embodiment retrieval",
        "",
        "Full human–robot track",
        "",
        table_retrieval(rows, "all"),
        "",
        "Robot-only track",
        "",
        table_retrieval(rows, "robot-only"),
        "",
        "## Where GALA stands",
        "",
    ]
    for key, what in (("finger_deg", "finger error (°)"), ("position_cm", "position error (cm)"),
                      ("rotation_deg", "rotation error (°)")):
        if _has_motion(rows, key):
            lines += _ranking(rows, lambda r, key=key: [x.get(key) for x in r["probe"]], "lower", what)
    lines += _ranking(rows, lambda r: [100 * x["mean_ap"] for x in r["retrieval"].get("all", []) if x], "higher",
                      "mAP, human–robot track (%)")
    lines += _ranking(rows, lambda r: [100 * x["mean_ap"] for x in r["retrieval"].get("robot-only", []) if x],
                      "higher", "mAP, robot-only track (%)")
    lines += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""]
    (folder / "report.md").write_text("\n".join(lines))
    summary = {m: {"label": r["label"], "probe": r["probe"],
                   "retrieval": {t: [x for x in v] for t, v in r["retrieval"].items()}} for m, r in rows.items()}
    (folder / "results.json").write_text(json.dumps(summary, indent=1) + "\n")


RETRIEVAL_LABELS_TEXT = ("grasp", "hold", "release")
