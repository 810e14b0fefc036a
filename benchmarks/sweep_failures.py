#!/usr/bin/env python
"""Where the 0 % cells of a wiping sweep stop: per (value, method) with no success, the furthest phase each
failed trial reached, how many pressed the board (mean F_n > 0) and how hard, and how many erased at least half
the board yet failed; with --rerun N, up to N of those are run again (the same seed, the same episode) to show
which other success condition failed at the end (the sponge held by both pads, lifted clear of the board) and the
last step it was held.

usage: python benchmarks/sweep_failures.py results/cpu [--param board_raise] [--rerun 5]   (MUJOCO_GL=egl)
"""
import argparse
import collections
import json
from pathlib import Path

import numpy as np


def zero_cells(out, param):
    """[(value, method, task, rows)] of the sweep's records without a success."""
    cells = []
    for folder in sorted(Path(out, "sweeps").glob(f"{param}=*")):
        for path in sorted(folder.glob("eval_*.jsonl")):
            rows = [json.loads(line) for line in path.read_text().splitlines()]
            if rows and not any(r["success"] for r in rows):
                cells.append((float(folder.name.partition("=")[2]), rows[0]["run"]["method"], rows[0]["run"]["task"],
                              rows))
    return cells


def half_erased(rows):
    return [r["seed"] for r in rows if r["metrics"].get("wiping_score", 0) >= 0.5]


def end_state(out, param, value, method, task, seeds):
    from phaforce_bench.core.executor import run_episode
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    spec = get_task(task)
    env = spec.make_env("state", **{param: value})
    policy, _ = load_policy(Path(out) / "runs" / f"{method}_{spec.demo_task}" / "policy.pt", task=spec)
    states = []
    for seed in seeds:
        ep, _ = run_episode(env, spec, policy, seed=seed)
        last = ep.evaluations[-1]
        held = np.flatnonzero([e["sponge_grasped"] for e in ep.evaluations])
        states.append(f"{seed}: erased {last['erased_fraction']:.2f}, held {last['sponge_grasped']}, lifted "
                      f"{last['sponge_lifted']}, last held at step {int(held[-1]) if len(held) else -1}")
    return states


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("out")
    p.add_argument("--param", default="board_raise")
    p.add_argument("--rerun", type=int, default=0, help="rerun up to N half-erased failures per cell")
    args = p.parse_args()
    print("| value | method | phase reached (failures) | trials pressing | their mean F_n (N) | over-pressure | "
          "erased >= half, failed |")
    print("|---|---|---|---|---|---|---|")
    cells = zero_cells(args.out, args.param)
    for value, method, task, rows in cells:
        phases = collections.Counter(r["phase_reached"] for r in rows)
        pressing = [r["metrics"] for r in rows if r["metrics"].get("mean_normal_force", 0) > 0]
        force = np.mean([m["mean_normal_force"] for m in pressing]) if pressing else 0.0
        over = np.mean([m["over_pressure_ratio"] for m in pressing]) if pressing else 0.0
        print(f"| {value:g} | {method} | {', '.join(f'{k} {n}' for k, n in phases.most_common())} | {len(pressing)} | "
              f"{force:.1f} | {over:.0%} | {len(half_erased(rows))} |", flush=True)
    for value, method, task, rows in cells if args.rerun else ():
        seeds = half_erased(rows)[: args.rerun]
        if seeds:
            print(f"\n{method} at {args.param}={value:g}: " + "; ".join(end_state(args.out, args.param, value, method,
                                                                                   task, seeds)), flush=True)


if __name__ == "__main__":
    main()
