"""Where the 0 % cells of a wiping sweep stop: per (value, method) with no success, the furthest phase each
failed trial reached, how many pressed the board (mean F_n > 0) and how hard, and how many erased at least half
the board yet failed; with --rerun N, up to N of those are run again (the same seed, the same episode) to show
which other success condition failed at the end (the sponge held by both pads, lifted clear of the board) and the
last step it was held.

Reads the sweep's records, RESULTS/sweeps/PARAM=VALUE/eval_*.jsonl (and the run's own evaluations its same_as.json
names), one row per training seed, and reruns with the policy each record names, RESULTS/runs/<run>/policy.pt.

    phaforce-bench diag sweep-failures --results results/cpu [--param board_raise] [--rerun 5]
"""

import collections
import json
from pathlib import Path

import numpy as np

from phaforce_bench.app.diag.probe import Probe, add_env_argument, add_out_argument, check_out, env_overrides, \
    write_rows
from phaforce_bench.app.options import NON_NEGATIVE
from phaforce_bench.reporting.summary import SUMMARY_SUFFIX, TRIALS_SUFFIX


def add_arguments(p):
    p.add_argument("--results", required=True, metavar="DIR", help="a results folder with sweeps/ and runs/, "
                                                                   "e.g. results/cpu")
    p.add_argument("--param", default="board_raise", help="the swept environment parameter (default board_raise)")
    p.add_argument("--rerun", type=NON_NEGATIVE, default=0, metavar="N", help="rerun up to N half-erased failures per cell")
    add_env_argument(p)
    add_out_argument(p)


def zero_cells(results, param):
    """[(value, method, task, rows, run folder name)] of the sweep's records without a success: each training
    seed's record on its own, and the points that are the run's own evaluations (same_as.json) under the swept
    task."""
    from phaforce_bench.app.runner.report import sweep_points

    cells = []
    for folder in sorted(Path(results, "sweeps").glob(f"{param}=*")):
        for summary, swept in sweep_points(results, folder):
            path = summary.with_name(summary.name.replace(SUMMARY_SUFFIX, TRIALS_SUFFIX))
            rows = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
            if rows and not any(r["success"] for r in rows):
                run = rows[0]["run"]
                cells.append((float(folder.name.partition("=")[2]), run["method"], swept or run["task"], rows,
                              Path(run["checkpoint"]).parent.name))
    return cells


def half_erased(rows):
    return [r["seed"] for r in rows if r["metrics"].get("wiping_score", 0) >= 0.5]


def end_state(results, param, value, run, task, seeds, env=None):
    """Per seed, the rerun's end with the policy of RESULTS/runs/<run>/: erased fraction, held, lifted and the last
    step held (-1: never)."""
    probe = Probe(Path(results) / "runs" / run / "policy.pt", task, env)
    states = []
    for seed in seeds:
        ep, _ = probe.episode(seed, **{param: value})
        last = ep.evaluations[-1]
        held = np.flatnonzero([e["sponge_grasped"] for e in ep.evaluations])
        states.append({"seed": seed, "erased": float(last["erased_fraction"]), "held": bool(last["sponge_grasped"]),
                       "lifted": bool(last["sponge_lifted"]), "last_held": int(held[-1]) if len(held) else -1})
    probe.close()
    return states


def main(args):
    if not Path(args.results, "sweeps").is_dir():
        raise FileNotFoundError(f"--results {args.results}: no sweeps/ folder (phaforce-bench run --sweep writes it)")
    check_out(args)
    env = env_overrides(args, args.param)
    print("| value | run | phase reached (failures) | trials pressing | their mean F_n (N) | over-pressure | "
          "erased >= half, failed |")
    print("|---|---|---|---|---|---|---|")
    cells = zero_cells(args.results, args.param)
    rows = []
    for value, method, task, records, run in cells:
        phases = collections.Counter(r["phase_reached"] for r in records)
        pressing = [r["metrics"] for r in records if r["metrics"].get("mean_normal_force", 0) > 0]
        force = np.mean([m["mean_normal_force"] for m in pressing]) if pressing else 0.0
        over = np.mean([m["over_pressure_ratio"] for m in pressing]) if pressing else 0.0
        rows.append({"value": value, "method": method, "run": run, "task": task, "trials": len(records),
                     "phase_reached": dict(phases.most_common()), "trials_pressing": len(pressing),
                     "mean_F_n": float(force), "over_pressure": float(over),
                     "half_erased_failed": len(half_erased(records))})
        print(f"| {value:g} | {run} | {', '.join(f'{k} {n}' for k, n in phases.most_common())} | {len(pressing)} | "
              f"{force:.1f} | {over:.0%} | {len(half_erased(records))} |", flush=True)
    for row, (value, method, task, records, run) in zip(rows, cells) if args.rerun else ():
        seeds = half_erased(records)[: args.rerun]
        if seeds:
            row["reruns"] = end_state(args.results, args.param, value, run, task, seeds, env)
            print(f"\n{run} at {args.param}={value:g}: " + "; ".join(
                f"{s['seed']}: erased {s['erased']:.2f}, held {s['held']}, lifted {s['lifted']}, last held at step "
                f"{s['last_held']}" for s in row["reruns"]), flush=True)
    write_rows(args, rows)
