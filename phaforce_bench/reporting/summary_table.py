"""The Markdown table of `phaforce-bench eval` summaries of any profiles and tasks, built from their records (never
from file names): what `phaforce-bench diag eval-table` prints.

Unlike the paper's tables (`phaforce-bench tables`: one profile, the five tasks), one row per (method, profile) and
one column per task that any summary evaluated, then the wiping figures and the failed trials by the furthest phase
they reached."""

from phaforce_bench.core.registry import get_task, task_names
from phaforce_bench.lib.stats import format_rate


def summary_markdown(summaries):
    """summaries: load_summaries' {(method, profile): {task: results}} -> the table, the wiping lines and the
    failures by phase, as one Markdown text."""
    seen = {t for by_task in summaries.values() for t in by_task}
    tasks = [t for t in task_names() if t in seen] + sorted(seen - set(task_names()))
    lines = ["| method | profile | " + " | ".join(tasks) + " |", "|---|---|" + "---|" * len(tasks)]
    for (method, profile), by_task in summaries.items():
        cells = [format_rate(by_task[t]["successes"], by_task[t]["trials"]) if t in by_task else "-" for t in tasks]
        lines.append(f"| {method} | {profile} | " + " | ".join(cells) + " |")
    lines.append("")
    for (method, profile), by_task in summaries.items():
        for t, r in by_task.items():
            m = r["metrics"]
            if "mean_normal_force" in m:
                lines.append(f"- {method} on {t}: wiping score {m['wiping_score']:.2f}, mean F_n "
                             f"{m['mean_normal_force']:.1f} N, over-pressure {100 * m['over_pressure_ratio']:.1f} %, "
                             f"under-pressure {100 * m['under_pressure_ratio']:.1f} %")
    lines += ["", "Failed trials by the furthest phase they reached (the task's labeller on the trial's signals):", ""]
    for (method, profile), by_task in summaries.items():
        parts = []
        for t in tasks:
            failed = by_task.get(t, {}).get("failures_by_phase_reached")
            if failed:  # in the task's declared phase order
                parts.append(f"{t}: " + ", ".join(f"{p} {failed[p]}" for p in get_task(t).phase_names if p in failed))
        if parts:
            lines.append(f"- {method}: " + "; ".join(parts))
    return "\n".join(lines)
