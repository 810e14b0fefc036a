"""What a finished (or partly finished) run leaves beside its data: the tables and the run's record.

    out/tables/<table>.md|.csv|.tex   the paper's tables from the run's eval records, and the paper's own beside
    out/plots/success_rates.png       SR bars with their Wilson intervals, per task and method
    out/plots/normal_force_<task>.png F_n distributions while wiping, per method (Wipe-ID, Wipe-OOD)
    out/tables/sweep_<param>_<task>.*, out/plots/sweep_<param>_<task>.png   the curves of `--sweep` runs
    out/summary.md                    all tables in one Markdown file, the simulation's first
    out/run.json                      the command, the resolved profile, code version, machine, seeds, wall times
"""

import dataclasses
import datetime
import json
from pathlib import Path

from phaforce_bench.io import atomic_write_json, atomic_write_text
from phaforce_bench.machine import machine_description
from phaforce_bench.plots import plot_force_histograms, plot_success_rates, plot_sweep
from phaforce_bench.tables import RecordError, all_tables, load_summaries, sweep_table, to_markdown, write_tables
from phaforce_bench.version import code_version


def update_run_record(out, profile, command, timing):
    """Fold this session's timing into out/run.json (a run may take several sessions: each is kept)."""
    path = Path(out) / "run.json"
    record = json.loads(path.read_text()) if path.exists() else {"sessions": []}
    record.update(command=command, profile=dataclasses.asdict(profile), code_version=code_version(),
                  machine=machine_description(), seeds={"demonstrations": f"{profile.demo_seed} + i",
                                                        "trials": f"{profile.eval_seed} + i"})
    record["sessions"].append({"date": datetime.date.today().isoformat(), "code_version": code_version(),
                               "wall_s": round(timing["wall_s"], 1), "jobs_run": len(timing["finished"]),
                               "jobs_skipped": len(timing["skipped"]), "failed": timing["failed"],
                               "job_wall_s": {k: round(v, 1) for k, v in timing["durations"].items()}})
    record["total_wall_s"] = round(sum(s["wall_s"] for s in record["sessions"]), 1)
    atomic_write_json(path, record)
    return record


def sweep_tables(out, profile):
    """One table per (parameter, task) swept in out/sweeps/<param>=<value>/."""
    points = {}  # param -> value -> summaries
    for folder in sorted(Path(out, "sweeps").glob("*=*")):
        param, _, value = folder.name.partition("=")
        files = sorted(folder.glob("eval_*.summary.json"))
        if files:
            points.setdefault(param, {})[float(value)] = load_summaries(files)
    tables = []
    for param, by_value in points.items():
        tasks = sorted({t for summaries in by_value.values() for tasks in summaries.values() for t in tasks})
        tables += [sweep_table(by_value, param, t) for t in tasks]
    return tables


def write_report(out, profile):
    """Tables and summary.md from out/eval's records; returns the summary's Markdown ("" without records)."""
    out = Path(out)
    files = sorted((out / "eval").glob("eval_*.summary.json"))
    if not files:
        return ""
    try:
        summaries = load_summaries(files)
    except RecordError as e:
        raise ValueError(f"{out}: {e}") from None
    ours, paper = all_tables(summaries, profile.policy_profile)
    write_tables(ours + paper, out / "tables")
    (out / "plots").mkdir(exist_ok=True)
    plot_success_rates(ours[0], out / "plots" / "success_rates.png")
    for task in ("wipe-id", "wipe-ood"):
        by_method = {m: tasks[task] for (m, p), tasks in summaries.items() if task in tasks and p == profile.policy_profile}
        if any("histograms" in r for r in by_method.values()):
            plot_force_histograms(by_method, task, out / "plots" / f"normal_force_{task}.png")
    parts = [f"# phaforce-bench run, profile `{profile.name}`\n", "## This benchmark (simulation)\n"]
    parts += [f"{t.caption}\n\n{to_markdown(t)}\n" for t in ours]
    parts += ["## The paper (real robot), for comparison\n"] + [f"{t.caption}\n\n{to_markdown(t)}\n" for t in paper]
    for table in sweep_tables(out, profile):
        write_tables([table], out / "tables")
        plot_sweep(table, table.name.split("_")[1], out / "plots" / f"{table.name}.png")
        parts += [f"## Sweep: {table.caption}\n\n{to_markdown(table)}\n"]
    text = "\n".join(parts)
    atomic_write_text(out / "summary.md", text)
    return text
