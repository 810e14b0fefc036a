"""Markdown table of `phaforce-bench eval` summaries, built from their records (never from file names).

    python benchmarks/eval_table.py results/eval_*.summary.json

One row per (method, profile); one column per task that any summary evaluated, in the registry's order.
"""

import json
import sys
from pathlib import Path

from phaforce_bench.registry import get_task, task_names
from phaforce_bench.stats import format_rate


def load(paths):
    rows = {}
    for path in paths:
        record = json.loads(Path(path).read_text())
        if "run" not in record:
            raise SystemExit(f"{path}: no run record (written before records existed): re-run the evaluation")
        run, results = record["run"], record["results"]
        key = (run["method"], run.get("profile") or "?")
        if run["task"] in rows.setdefault(key, {}):
            raise SystemExit(f"{path}: a second evaluation of {key[0]} ({key[1]}) on {run['task']}")
        rows[key][run["task"]] = results
    return rows


def main(paths):
    rows = load(paths)
    seen = {t for by_task in rows.values() for t in by_task}
    tasks = [t for t in task_names() if t in seen] + sorted(seen - set(task_names()))
    print("| method | profile | " + " | ".join(tasks) + " |")
    print("|---|---|" + "---|" * len(tasks))
    for (method, profile), by_task in rows.items():
        cells = [format_rate(by_task[t]["successes"], by_task[t]["trials"]) if t in by_task else "-" for t in tasks]
        print(f"| {method} | {profile} | " + " | ".join(cells) + " |")
    print()
    for (method, profile), by_task in rows.items():
        for t, r in by_task.items():
            m = r["metrics"]
            if "mean_normal_force" in m:
                print(f"- {method} on {t}: wiping score {m['wiping_score']:.2f}, mean F_n {m['mean_normal_force']:.1f} N, "
                      f"over-pressure {100 * m['over_pressure_ratio']:.1f} %, under-pressure {100 * m['under_pressure_ratio']:.1f} %")
    print()
    print("Failed trials by the furthest phase they reached (the task's labeller on the trial's signals):")
    print()
    for (method, profile), by_task in rows.items():
        parts = []
        for t in tasks:
            failed = by_task.get(t, {}).get("failures_by_phase_reached")
            if failed:  # in the task's declared phase order
                parts.append(f"{t}: " + ", ".join(f"{p} {failed[p]}" for p in get_task(t).phase_names if p in failed))
        if parts:
            print(f"- {method}: " + "; ".join(parts))


if __name__ == "__main__":
    main(sys.argv[1:])
