#!/usr/bin/env python
"""Learning curves: success rate (20 trials, Wilson 95 % interval) and validation loss against training steps.

usage: python benchmarks/plot_learning_curves.py [--method dp] [--runs runs] [--out docs/learning_curves.png]
Reads the evaluation summaries `benchmarks/cpu_runs.sh` writes (CURVES=1): <curves>/
curve_<method>_<task>_step<N>.summary.json for the kept checkpoints (--curves, default results/archive/learning) and
<evals>/eval_<method>_<task>.summary.json for the final one (--evals, default results/archive/protocol_v2/per_method),
and the validation losses of runs/<method>_<demo task>/log.csv. Writes the figure and <curves>/curves_<method>.json
(the plotted numbers, so the figure can be checked without the runs).
"""
import argparse
import csv
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402

from phaforce_bench.lib.io import atomic_write_text  # noqa: E402
from phaforce_bench.reporting.plots import save_figure  # noqa: E402
from phaforce_bench.core.registry import get_task  # noqa: E402


def val_losses(log_csv):
    """step -> validation loss from a training log (the rows that carry one)."""
    out = {}
    with open(log_csv) as f:
        for row in csv.DictReader(f):
            if row.get("val_loss"):
                out[int(row["step"])] = float(row["val_loss"])
    return out


def curve(method, task, runs, curves, evals):
    """[(step, successes, trials, wilson95, val_loss)] for one method and task, sorted by step."""
    points = {}
    for path in sorted(curves.glob(f"curve_{method}_{task}_step*.summary.json")):
        step = int(re.search(r"_step(\d+)\.summary\.json$", path.name).group(1))
        points[step] = json.loads(path.read_text())
    final = evals / f"eval_{method}_{task}.summary.json"
    run = runs / f"{method}_{get_task(task).demo_task}"
    if final.exists() and (run / "config.json").exists():
        points[json.loads((run / "config.json").read_text())["train_steps"]] = json.loads(final.read_text())
    losses = val_losses(run / "log.csv") if (run / "log.csv").exists() else {}
    return _rows(points, losses), losses


def _rows(points, losses):
    rows = []
    for step, summary in sorted(points.items()):
        r = summary["results"]
        near = min(losses, key=lambda s: abs(s - step)) if losses else None
        rows.append({"step": step, "successes": r["successes"], "trials": r["trials"], "wilson95": r["wilson95"],
                     "val_loss": losses[near] if near is not None and abs(near - step) <= 250 else None})
    return rows


def width_seen_curve(task, curves):
    """Part 1's learning curve of the width-seen DP (<curves>/eval_dp_<task>_step<N>.summary.json)."""
    points = {}
    for path in sorted(curves.glob(f"eval_dp_{task}_step*.summary.json")):
        points[int(re.search(r"_step(\d+)\.summary\.json$", path.name).group(1))] = json.loads(path.read_text())
    return _rows(points, {})


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="dp")
    ap.add_argument("--tasks", nargs="*", default=["charger", "usb", "drawer", "wipe-id", "wipe-ood"])
    ap.add_argument("--runs", default="runs")
    ap.add_argument("--curves", default="results/archive/learning")
    ap.add_argument("--evals", default="results/archive/protocol_v2/per_method")
    ap.add_argument("--out", default="docs/learning_curves.png")
    args = ap.parse_args()
    runs, curves_dir, evals = Path(args.runs), Path(args.curves), Path(args.evals)
    curves, series = {}, {}
    for t in args.tasks:
        rows, losses = curve(args.method, t, runs, curves_dir, evals)
        if rows:
            curves[t], series[t] = rows, losses
    if not curves:
        raise SystemExit(f"no evaluation summaries of {args.method!r} under {curves_dir}: run benchmarks/cpu_runs.sh "
                         f"with CURVES=1 first")
    fig, (ax_sr, ax_loss) = plt.subplots(1, 2, figsize=(10, 3.8))
    def plot_sr(rows, **kw):
        sr = [100 * r["successes"] / r["trials"] for r in rows]
        lo = [s - 100 * r["wilson95"][0] for s, r in zip(sr, rows)]
        hi = [100 * r["wilson95"][1] - s for s, r in zip(sr, rows)]
        return ax_sr.errorbar([r["step"] for r in rows], sr, yerr=[lo, hi], capsize=3, **{"marker": "o", **kw})

    compare = {}
    for task, rows in curves.items():
        line = plot_sr(rows, label=task)
        seen = width_seen_curve(task, curves_dir) if args.method == "dp" else []  # part 1: the planner saw the width
        if seen:
            compare[task] = seen
            plot_sr(compare[task], color=line[0].get_color(), linestyle="--", marker="x", alpha=0.6,
                    label=f"{task}, width seen (part 1)")
        if series[task] and get_task(task).demo_task == task:  # wipe-ood shares wipe-id's run
            ax_loss.plot(*zip(*sorted(series[task].items())), label=task)
    ax_sr.set(xlabel="training steps", ylabel="success rate (%), 20 trials", ylim=(-3, 103),
              title=f"{args.method}: success (Wilson 95 %)")
    ax_loss.set(xlabel="training steps", ylabel="validation loss (EMA weights)", yscale="log",
                title=f"{args.method}: validation loss")
    for ax in (ax_sr, ax_loss):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(args.out)
    save_figure(fig, out, dpi=110)  # write, then rename: a killed run leaves the old figure
    record = {"success": curves, "val_loss": {t: sorted(v.items()) for t, v in series.items()},
              "width_seen_part1": compare}
    atomic_write_text(curves_dir / f"curves_{args.method}.json", json.dumps(record, indent=2) + "\n")
    print(f"wrote {out} and {curves_dir / f'curves_{args.method}.json'}")


if __name__ == "__main__":
    main()
