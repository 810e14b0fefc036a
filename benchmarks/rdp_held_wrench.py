"""RDP without its reactive path: the same trained policy, each chunk executed as planned (decoded once, with the
wrench of the planning instant held over the chunk) instead of re-decoded at every f_c step with the wrench
measured since. What RDP's fast decoder adds (or costs) in closed loop, on the same seeds as the registered runs.

    python benchmarks/rdp_held_wrench.py drawer [wipe-id ...] [--runs runs] [--trials 20] [--seed 1000]
        -> results/diagnostics/eval_rdp_held_wrench_<task>.jsonl (+ .summary.json)
    python benchmarks/paired.py rdp diagnostics/rdp_held_wrench --tasks drawer   # the paired comparison
"""

import argparse
import shlex
import sys
from pathlib import Path

from phaforce_bench.app.evaluate import evaluate, summary_path
from phaforce_bench.core.policy.base import FastOutput
from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.registry import get_task

VARIANT = "rdp_held_wrench"


def held_wrench(policy):
    """`policy` whose correct() leaves every step to its chunk (RDPPolicy.plan decodes it with the wrench of now)."""
    policy.correct = lambda obs, slow_action, chunk_index, chunk: FastOutput()
    return policy


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("tasks", nargs="+")
    p.add_argument("--runs", default="runs")
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--out", default="results/diagnostics")
    args = p.parse_args(argv)
    for name in args.tasks:
        spec = get_task(name)
        jsonl = Path(args.out) / f"eval_{VARIANT}_{name}.jsonl"
        if summary_path(jsonl).exists():
            print(f"{summary_path(jsonl)} exists: skipped")
            continue
        checkpoint = Path(args.runs) / f"rdp_{spec.demo_task}" / "policy.pt"
        policy, meta = load_policy(checkpoint, task=spec)
        header = {"command": "python " + shlex.join(sys.argv), "variant": VARIANT, "checkpoint": str(checkpoint)}
        summary = evaluate(held_wrench(policy), spec, trials=args.trials, seed=args.seed, jsonl=jsonl, header=header,
                           checkpoint=checkpoint, meta={**meta, **header})
        print(f"{VARIANT} on {name}: {summary['successes']}/{args.trials} -> {jsonl}")


if __name__ == "__main__":
    main()
