#!/usr/bin/env python
"""Learning curves: success rate (20 trials, Wilson 95 % interval) and validation loss against training steps.

usage: python benchmarks/plot_learning_curves.py [--method dp] [--runs runs] [--out docs/learning_curves.png]
Reads the evaluation summaries `benchmarks/dp_baselines.sh` writes (CURVES=1): results/learning/
curve_<method>_<task>_step<N>.summary.json for the kept checkpoints and results/eval_<method>_<task>.summary.json
for the final one, and the validation losses of runs/<method>_<demo task>/log.csv. Writes the figure and
results/learning/curves_<method>.json (the plotted numbers, so the figure can be checked without the runs).
"""
import argparse
import csv
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402

from phaforce_bench.io import atomic_write_text  # noqa: E402
from phaforce_bench.registry import get_task  # noqa: E402


def val_losses(log_csv):
    """step -> validation loss from a training log (the rows that carry one)."""
    out = {}
    with open(log_csv) as f:
        for row in csv.DictReader(f):
            if row.get("val_loss"):
                out[int(row["step"])] = float(row["val_loss"])
    return out


def curve(method, task, runs, results):
    """[(step, successes, trials, wilson95, val_loss)] for one method and task, sorted by step."""
    points = {}
    for path in sorted((results / "learning").glob(f"curve_{method}_{task}_step*.summary.json")):
        step = int(re.search(r"_step(\d+)\.summary\.json$", path.name).group(1))
        points[step] = json.loads(path.read_text())
    final = results / f"eval_{method}_{task}.summary.json"
    run = runs / f"{method}_{get_task(task).demo_task}"
    if final.exists() and (run / "config.json").exists():
        points[json.loads((run / "config.json").read_text())["train_steps"]] = json.loads(final.read_text())
    losses = val_losses(run / "log.csv") if (run / "log.csv").exists() else {}
    rows = []
    for step, summary in sorted(points.items()):
        r = summary["results"]
        near = min(losses, key=lambda s: abs(s - step)) if losses else None
        rows.append({"step": step, "successes": r["successes"], "trials": r["trials"], "wilson95": r["wilson95"],
                     "val_loss": losses[near] if near is not None and abs(near - step) <= 250 else None})
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="dp")
    ap.add_argument("--tasks", nargs="*", default=["charger", "usb", "drawer", "wipe-id", "wipe-ood"])
    ap.add_argument("--runs", default="runs")
    ap.add_argument("--results", default="results")
    ap.add_argument("--out", default="docs/learning_curves.png")
    args = ap.parse_args()
    runs, results = Path(args.runs), Path(args.results)
    curves = {t: curve(args.method, t, runs, results) for t in args.tasks}
    curves = {t: c for t, c in curves.items() if c}
    if not curves:
        raise SystemExit(f"no evaluation summaries of {args.method!r} under {results}: run benchmarks/dp_baselines.sh "
                         f"with CURVES=1 first")
    fig, (ax_sr, ax_loss) = plt.subplots(1, 2, figsize=(10, 3.8))
    for task, rows in curves.items():
        steps = [r["step"] for r in rows]
        sr = [100 * r["successes"] / r["trials"] for r in rows]
        lo = [s - 100 * r["wilson95"][0] for s, r in zip(sr, rows)]
        hi = [100 * r["wilson95"][1] - s for s, r in zip(sr, rows)]
        ax_sr.errorbar(steps, sr, yerr=[lo, hi], marker="o", capsize=3, label=task)
        loss = [(r["step"], r["val_loss"]) for r in rows if r["val_loss"] is not None]
        if loss and get_task(task).demo_task == task:  # wipe-ood shares wipe-id's run
            ax_loss.plot(*zip(*loss), marker="o", label=task)
    ax_sr.set(xlabel="training steps", ylabel="success rate (%), 20 trials", ylim=(-3, 103),
              title=f"{args.method}: success (Wilson 95 %)")
    ax_loss.set(xlabel="training steps", ylabel="validation loss (EMA weights)", title=f"{args.method}: validation loss")
    for ax in (ax_sr, ax_loss):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".partial" + out.suffix)
    fig.savefig(tmp, dpi=110)
    tmp.replace(out)  # write, then rename: a killed run leaves the old figure
    atomic_write_text(results / "learning" / f"curves_{args.method}.json", json.dumps(curves, indent=2) + "\n")
    print(f"wrote {out} and {results / 'learning' / f'curves_{args.method}.json'}")


if __name__ == "__main__":
    main()
