"""RDP without its reactive path: the same trained policy, each chunk executed as planned (decoded once, with the
wrench of the planning instant held over the chunk) instead of re-decoded at every f_c step with the wrench
measured since. What RDP's fast decoder adds (or costs) in closed loop, on the same seeds as the registered runs.

    phaforce-bench diag rdp-held-wrench --checkpoint runs/rdp_drawer/policy.pt --task drawer [--seeds 1000-1019]
        -> results/diagnostics/eval_rdp_held_wrench_drawer.jsonl (+ .summary.json)
    phaforce-bench diag paired rdp diagnostics/rdp_held_wrench --tasks drawer   # the paired comparison
"""

from pathlib import Path

from phaforce_bench.app.diag.probe import add_probe_arguments, check_out, env_overrides, write_rows
from phaforce_bench.app.options import command_record

VARIANT = "rdp_held_wrench"


def add_arguments(p):
    add_probe_arguments(p, seeds="1000-1019", checkpoint_help="an RDP checkpoint (policy.pt)")
    add_records_argument(p)


def add_records_argument(p):
    p.add_argument("--records", default="results/diagnostics", metavar="DIR",
                   help="where the evaluation records go, eval_<variant>_<task>.jsonl (default results/diagnostics)")


def contiguous(seeds):
    """(first seed, trials) of --seeds, which an evaluation record needs as a range (trial i has seed S + i)."""
    if list(seeds) != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError("--seeds: an evaluation runs a range of seeds, e.g. 1000-1019")
    return seeds[0], len(seeds)


def trial_rows(jsonl):
    """The per-trial outcome of an evaluation record: seed, success, failure reason."""
    import json

    return [{k: r[k] for k in ("seed", "success", "failure_reason")}
            for r in map(json.loads, Path(jsonl).read_text().splitlines())]


def held_wrench(policy):
    """`policy` whose correct() leaves every step to its chunk (RDPPolicy.plan decodes it with the wrench of now)."""
    from phaforce_bench.core.policy.base import FastOutput

    policy.correct = lambda obs, slow_action, chunk_index, chunk: FastOutput()
    return policy


def main(args):
    from phaforce_bench.app.evaluate import evaluate, summary_path
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    seed, trials = contiguous(args.seeds)
    check_out(args)
    env = env_overrides(args)
    spec = get_task(args.task)
    jsonl = Path(args.records) / f"eval_{VARIANT}_{spec.name}.jsonl"
    if summary_path(jsonl).exists():
        print(f"{summary_path(jsonl)} exists: skipped")
    else:
        policy, meta = load_policy(args.checkpoint, task=spec)
        if policy.name != "rdp":
            raise ValueError(f"--checkpoint {args.checkpoint}: a {policy.name!r} policy; rdp-held-wrench holds the "
                             "wrench of an RDP policy's chunks")
        header = {**{k: v for k, v in command_record(None).items() if k != "results"}, "variant": VARIANT,
                  "checkpoint": str(args.checkpoint)}
        summary = evaluate(held_wrench(policy), spec, trials=trials, seed=seed, jsonl=jsonl, header=header,
                           checkpoint=args.checkpoint, meta={**meta, **header}, env_overrides=env)
        print(f"{VARIANT} on {spec.name}: {summary['successes']}/{trials} -> {jsonl}")
    write_rows(args, trial_rows(jsonl), variant=VARIANT, records=str(jsonl))
