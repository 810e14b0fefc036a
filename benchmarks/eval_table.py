"""Markdown table of `phaforce-bench eval` summaries, built from their records (never from file names).

    python benchmarks/eval_table.py results/eval_*.summary.json

One row per (method, profile); one column per task that any summary evaluated, in the registry's order.
"""

import sys

from phaforce_bench.core.registry import get_task, task_names
from phaforce_bench.lib.stats import format_rate
from phaforce_bench.reporting.tables import RecordError, load_summaries


def load(paths):
    try:
        return load_summaries(paths)
    except RecordError as e:
        raise SystemExit(str(e)) from None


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
