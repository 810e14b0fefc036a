"""Paired comparison of two methods evaluated on the same seeds: per task, the trials only one of them solved and
McNemar's exact test (two-sided binomial on the discordant pairs; phaforce_bench.lib.stats.mcnemar_exact).
The runner and `phaforce-bench tables` print the same comparison for PhaForce (tables.paired_table); this script
compares any two, diagnostics included.

    python benchmarks/paired.py phaforce dp [--tasks charger usb drawer wipe-id wipe-ood] [--results results]

A method is read from <results>/eval_<method>_<task>.jsonl; "folder/name" reads <results>/folder/eval_<name>_<task>.jsonl
(e.g. diagnostics/slow_learned_fast_uniform, written by benchmarks/pb_isolation.py).
"""

import argparse
import json
from pathlib import Path

from phaforce_bench.lib.stats import mcnemar_exact
from phaforce_bench.reporting.tables import RecordError, paired_counts


def outcomes(results, method, task):
    folder, _, name = method.rpartition("/")
    path = Path(results) / folder / f"eval_{name}_{task}.jsonl"
    if not path.exists():
        return None
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {r["seed"]: bool(r["success"]) for r in rows if "seed" in r}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--tasks", nargs="*", default=["charger", "usb", "drawer", "wipe-id", "wipe-ood"])
    parser.add_argument("--results", default="results")
    args = parser.parse_args(argv)
    rows = []
    for task in args.tasks:
        a, b = outcomes(args.results, args.a, task), outcomes(args.results, args.b, task)
        if a is None or b is None:
            continue
        try:
            only_a, only_b = paired_counts(a, b, f"{args.a} and {args.b} on {task}")
        except RecordError as e:
            raise SystemExit(str(e)) from None
        rows.append(f"| {task} | {sum(a.values())}/{len(a)} | {sum(b.values())}/{len(b)} | {only_a} | {only_b} "
                    f"| {mcnemar_exact(only_a, only_b):.3f} |")
    if rows:  # nothing printed where no task has both methods' records
        print(f"| task | {args.a} | {args.b} | only {args.a} | only {args.b} | McNemar exact p |\n|---|---|---|---|---|---|")
        print("\n".join(rows))


if __name__ == "__main__":
    main()
