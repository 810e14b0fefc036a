"""Markdown table of `phaforce-bench eval` summaries: python benchmarks/eval_table.py results/eval_*.summary.json"""

import json
import sys
from pathlib import Path

from phaforce_bench.registry import get_task
from phaforce_bench.stats import format_rate

TASKS = ("charger", "usb", "drawer", "wipe-id", "wipe-ood")


def main(paths):
    rows = {}
    for path in paths:
        record = json.loads(Path(path).read_text())
        r = record["results"]
        method = Path(path).stem.replace(".summary", "")[len("eval_"):-len(r["task"]) - 1]
        rows.setdefault(method, {})[r["task"]] = r
    print("| method | " + " | ".join(TASKS) + " |")
    print("|---|" + "---|" * len(TASKS))
    for method, by_task in rows.items():
        cells = [format_rate(by_task[t]["successes"], by_task[t]["trials"]) if t in by_task else "-" for t in TASKS]
        print(f"| {method} | " + " | ".join(cells) + " |")
    print()
    for method, by_task in rows.items():
        for t in ("wipe-id", "wipe-ood"):
            if t in by_task:
                m = by_task[t]["metrics"]
                print(f"- {method} on {t}: wiping score {m['wiping_score']:.2f}, mean F_n {m['mean_normal_force']:.1f} N, "
                      f"over-pressure {100 * m['over_pressure_ratio']:.1f} %, under-pressure {100 * m['under_pressure_ratio']:.1f} %")
    print()
    print("Failed trials by the furthest phase they reached (the task's labeller on the trial's signals):")
    print()
    for method, by_task in rows.items():
        parts = []
        for t in TASKS:
            failed = by_task.get(t, {}).get("failures_by_phase_reached")
            if failed:  # in the task's declared phase order
                parts.append(f"{t}: " + ", ".join(f"{p} {failed[p]}" for p in get_task(t).phase_names if p in failed))
        if parts:
            print(f"- {method}: " + "; ".join(parts))


if __name__ == "__main__":
    main(sys.argv[1:])
