"""Where the 0 % cells of a wiping sweep stop: per (value, method) with no success, the furthest phase each
failed trial reached, how many pressed the board (mean F_n > 0) and how hard, and how many erased at least half
the board yet failed; with --rerun N, up to N of those are run again (the same seed, the same episode) to show
which other success condition failed at the end (the sponge held by both pads, lifted clear of the board) and the
last step it was held.

Reads the sweep's records, RESULTS/sweeps/PARAM=VALUE/eval_*.jsonl, and reruns with RESULTS/runs/METHOD_TASK/policy.pt.

    phaforce-bench diag sweep-failures --results results/cpu [--param board_raise] [--rerun 5]
"""

import collections
import json
from pathlib import Path

import numpy as np

from phaforce_bench.app.diag.probe import Probe, add_env_argument, add_out_argument, check_out, env_overrides, \
    write_rows
from phaforce_bench.app.options import NON_NEGATIVE


def add_arguments(p):
    p.add_argument("--results", required=True, metavar="DIR", help="a results folder with sweeps/ and runs/, "
                                                                   "e.g. results/cpu")
    p.add_argument("--param", default="board_raise", help="the swept environment parameter (default board_raise)")
    p.add_argument("--rerun", type=NON_NEGATIVE, default=0, metavar="N", help="rerun up to N half-erased failures per cell")
    add_env_argument(p)
    add_out_argument(p)


def zero_cells(results, param):
    """[(value, method, task, rows)] of the sweep's records without a success."""
    cells = []
    for folder in sorted(Path(results, "sweeps").glob(f"{param}=*")):
        for path in sorted(folder.glob("eval_*.jsonl")):
            rows = [json.loads(line) for line in path.read_text().splitlines()]
            if rows and not any(r["success"] for r in rows):
                cells.append((float(folder.name.partition("=")[2]), rows[0]["run"]["method"], rows[0]["run"]["task"],
                              rows))
    return cells


def half_erased(rows):
    return [r["seed"] for r in rows if r["metrics"].get("wiping_score", 0) >= 0.5]


def end_state(results, param, value, method, task, seeds, env=None):
    """Per seed, the rerun's end: erased fraction, held, lifted and the last step held (-1: never)."""
    from phaforce_bench.core.registry import get_task

    spec = get_task(task)
    probe = Probe(Path(results) / "runs" / f"{method}_{spec.demo_task}" / "policy.pt", task, env)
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
    print("| value | method | phase reached (failures) | trials pressing | their mean F_n (N) | over-pressure | "
          "erased >= half, failed |")
    print("|---|---|---|---|---|---|---|")
    cells = zero_cells(args.results, args.param)
    rows = []
    for value, method, task, records in cells:
        phases = collections.Counter(r["phase_reached"] for r in records)
        pressing = [r["metrics"] for r in records if r["metrics"].get("mean_normal_force", 0) > 0]
        force = np.mean([m["mean_normal_force"] for m in pressing]) if pressing else 0.0
        over = np.mean([m["over_pressure_ratio"] for m in pressing]) if pressing else 0.0
        rows.append({"value": value, "method": method, "task": task, "trials": len(records),
                     "phase_reached": dict(phases.most_common()), "trials_pressing": len(pressing),
                     "mean_F_n": float(force), "over_pressure": float(over),
                     "half_erased_failed": len(half_erased(records))})
        print(f"| {value:g} | {method} | {', '.join(f'{k} {n}' for k, n in phases.most_common())} | {len(pressing)} | "
              f"{force:.1f} | {over:.0%} | {len(half_erased(records))} |", flush=True)
    for row, (value, method, task, records) in zip(rows, cells) if args.rerun else ():
        seeds = half_erased(records)[: args.rerun]
        if seeds:
            row["reruns"] = end_state(args.results, args.param, value, method, task, seeds, env)
            print(f"\n{method} at {args.param}={value:g}: " + "; ".join(
                f"{s['seed']}: erased {s['erased']:.2f}, held {s['held']}, lifted {s['lifted']}, last held at step "
                f"{s['last_held']}" for s in row["reruns"]), flush=True)
    write_rows(args, rows)
