"""What a finished (or partly finished) run leaves beside its data: the tables and the run's record.

    out/tables/<table>.md|.csv|.tex   the paper's tables from the run's eval records, and the paper's own beside
    out/plots/success_rates.png       SR bars with their Wilson intervals, per task and method
    out/plots/normal_force_<task>.png F_n distributions while wiping, per method (Wipe-ID, Wipe-OOD)
    out/plots/episode_phaforce_<task>.png  PhaForce's contact probability, phase belief and F_z over one trial
                                      (a `plot` job of the plan, not written here)
    out/tables/sweep_<param>_<task>.*, out/plots/sweep_<param>_<task>.png   the curves of `--sweep` runs
    out/configs/<run>.json            each trained policy's resolved config (runs/ itself holds checkpoints: not
                                      for committing)
    out/summary.md                    all tables in one Markdown file, the simulation's first
    out/run.json                      the command, the resolved profile, code version, machine, seeds, wall times
"""

import dataclasses
import datetime
import json
import re
from pathlib import Path

from phaforce_bench.lib.io import atomic_write_json, atomic_write_text
from phaforce_bench.lib.machine import machine_description
from phaforce_bench.reporting.plots import plot_force_histograms, plot_success_rates, plot_sweep
from phaforce_bench.reporting.summary import RUN, SUMMARY_GLOB
from phaforce_bench.reporting.tables import (RecordError, all_rows, all_tables, load_outcomes, load_summaries, main_table,
                                   sweep_table, to_markdown, write_tables)
from phaforce_bench.lib.version import code_version


def recorded_durations(out, jobs=(), machine=None):
    """{job name: seconds} of the jobs earlier sessions of the run in `out` finished on this machine (run.json; {}
    if none): a session whose record names another machine, or names none by its CPU family, model and stepping,
    is left out (rates.same_machine; `machine`: the description to compare with, default this machine's), since
    its seconds say nothing of this machine's. A job stopped with its session and resumed by a later one (a
    training) counts all its parts. A finished training among `jobs` counts at least the time its own logs carry
    over its sessions (logged_training_seconds): run.json kept only the last part of a training resumed before it
    recorded interrupted parts, and none of one that another process ran with the job's command. Those logs are in
    runs/, which is never committed: they were written where the folder is. A job finished by two sessions counts
    the longer time (the later may only have found its work done, in seconds)."""
    from phaforce_bench.app.runner.rates import same_machine

    path = Path(out) / "run.json"
    sessions = json.loads(path.read_text()).get("sessions", []) if path.exists() else []
    here = machine or machine_description()
    sessions = [s for s in sessions if same_machine(s.get("machine"), here)]
    done = {}
    for session in sessions:  # a job finished in two sessions: the longer (a later one may have found it done)
        for name, s in session.get("job_wall_s", {}).items():
            if name not in session.get("failed", {}):
                done[name] = max(s, done.get(name, 0.0))
    for session in sessions:
        for name, s in session.get("job_interrupted_s", {}).items():
            if name in done:
                done[name] += s
    for job in jobs:
        if job.kind == "train" and job.done.exists():
            logged = logged_training_seconds(job.done.parent)
            if logged is not None and logged > done.get(job.name, 0.0):
                done[job.name] = logged
    return done


def logged_training_seconds(run):
    """The seconds a training in folder `run` trained over all its sessions: the sum over its stages' logs
    (log*.csv) of the last row's elapsed_s, which the training loop carries across a resume; None without logs."""
    from phaforce_bench.core.training.csvlog import last_elapsed

    stages = [s for s in map(last_elapsed, sorted(Path(run).glob("log*.csv"))) if s is not None]
    return sum(stages) if stages else None


def update_run_record(out, profile, command, timing, session=None):
    """Fold this session's timing into out/run.json (a run may take several sessions: each is kept; a record
    written again by the same session, named by `session`, replaces its entry)."""
    path = Path(out) / "run.json"
    record = json.loads(path.read_text()) if path.exists() else {"sessions": []}
    if session and record["sessions"] and record["sessions"][-1].get("session") == session:
        record["sessions"].pop()
    record.update(command=command, profile=dataclasses.asdict(profile), code_version=code_version(),
                  machine=machine_description(), seeds={"demonstrations": f"{profile.demo_seed} + i",
                                                        "trials": f"{profile.eval_seed} + i"})
    record["sessions"].append({"session": session, "date": datetime.date.today().isoformat(),
                               "code_version": code_version(), "machine": machine_description(),
                               "wall_s": round(timing["wall_s"], 1), "jobs_run": len(timing["finished"]),
                               "jobs_skipped": len(timing["skipped"]), "failed": timing["failed"],
                               "job_wall_s": {k: round(v, 1) for k, v in timing["durations"].items()},
                               "job_interrupted_s": {k: round(v, 1) for k, v in timing.get("interrupted", {}).items()}})
    record["total_wall_s"] = round(sum(s["wall_s"] for s in record["sessions"]), 1)
    atomic_write_json(path, record)
    return record


def _checkpoint_sha(summary_file):
    return json.loads(Path(summary_file).read_text()).get(RUN, {}).get("checkpoint_sha256")


SWEEP_ALIASES = "same_as.json"  # in sweeps/<param>=<value>/: the points that are the run's own evaluations


def record_sweep_aliases(out, param, aliases):
    """Write plan.sweep_aliases' points into out/sweeps/<param>=<value>/same_as.json ({task: {"source": task,
    "methods": [...]}}), merged with what an earlier run of the folder recorded (its methods kept)."""
    for value, by_task in aliases.items():
        path = Path(out) / "sweeps" / f"{param}={value:g}" / SWEEP_ALIASES
        recorded = json.loads(path.read_text()) if path.exists() else {}
        for task, (source, methods) in by_task.items():
            before = recorded.get(task, {})
            kept = before.get("methods", []) if before.get("source") == source else []
            recorded[task] = {"source": source, "methods": sorted(set(kept) | set(methods))}
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(path, recorded)


def sweep_points(out, folder):
    """[(summary file, swept task)] of a sweep folder out/sweeps/<param>=<value>/: its own records (swept task None:
    the record's own), then the run's own evaluations in out/eval that its same_as.json names for a swept task."""
    folder = Path(folder)
    points = [(f, None) for f in sorted(folder.glob(SUMMARY_GLOB))]
    path = folder / SWEEP_ALIASES
    for task, alias in (json.loads(path.read_text()) if path.exists() else {}).items():
        name = re.compile(rf"eval_(?P<method>.+)_{re.escape(alias['source'])}(_seed\d+)?\.summary\.json")  # plan's
        points += [(f, task) for f in sorted(Path(out, "eval").glob(SUMMARY_GLOB))
                   if (match := name.fullmatch(f.name)) and match["method"] in alias["methods"]]
    return points


def _aliased_summaries(points):
    """({(method, profile): {task: results}}, {task: source}) of a folder's sweep_points that are out/eval's own
    evaluations (same_as.json), keyed by the swept task."""
    by_task = {}
    for f, task in points:
        if task is not None:
            by_task.setdefault(task, []).append(f)
    cells, sources = {}, {}
    for task, files in by_task.items():
        for key, tasks in load_summaries(files).items():
            (source, results), = tasks.items()
            cells.setdefault(key, {})[task] = results
            sources[task] = source
    return cells, sources


def sweep_tables(out, profile):
    """(parameter, table) for each (parameter, task) swept in out/sweeps/<param>=<value>/, from the sweep records of
    policies that out/eval evaluated (the same checkpoint file): a sweep of policies since retrained, e.g. one
    committed beside a fresh clone's new training, is left out rather than mixed in. A point that is one of the
    run's own evaluations (same_as.json) is read from out/eval, and the table's caption says which."""
    current = {_checkpoint_sha(f) for f in Path(out, "eval").glob(SUMMARY_GLOB)}
    points, sources = {}, {}  # param -> value -> summaries; param -> task -> value -> source task
    for folder in sorted(Path(out, "sweeps").glob("*=*")):
        param, _, value = folder.name.partition("=")
        folder_points = sweep_points(out, folder)
        files = [f for f, task in folder_points if task is None and _checkpoint_sha(f) in current]
        summaries = load_summaries(files) if files else {}
        aliased, from_tasks = _aliased_summaries(folder_points)
        for key, tasks in aliased.items():  # a record of the point itself (run before aliases existed) stands
            for task, results in tasks.items():
                summaries.setdefault(key, {}).setdefault(task, results)
        for task, source in from_tasks.items():
            sources.setdefault(param, {}).setdefault(task, {})[float(value)] = source
        if summaries:
            points.setdefault(param, {})[float(value)] = summaries
    tables = []
    for param, by_value in points.items():
        tasks = sorted({t for summaries in by_value.values() for tasks in summaries.values() for t in tasks})
        tables += [(param, sweep_table(by_value, param, t, sources.get(param, {}).get(t))) for t in tasks]
    return tables


def copy_configs(out):
    """out/runs/<run>/config.json -> out/configs/<run>.json: the resolved training configs of the finished trainings
    (their `done` marker) beside the tables; an unfinished one's is left out (and removed if copied before)."""
    for config in sorted(Path(out).glob("runs/*/config.json")):
        copy = Path(out) / "configs" / f"{config.parent.name}.json"
        if (config.parent / "done").exists():
            atomic_write_text(copy, config.read_text())
        elif copy.exists():
            copy.unlink()


REPORT_TABLES = ".report_tables"  # in tables/: the names of the tables the last report wrote, one per line


def _remove_stale_tables(folder, written):
    """Remove the tables an earlier report wrote that this one did not (their records moved aside, say), so no table
    outlives its records; tables other commands wrote there (`tables --against`'s change) are not the report's."""
    manifest = folder / REPORT_TABLES
    before = manifest.read_text().split() if manifest.exists() else []
    for name in sorted(set(before) - set(written)):
        for suffix in (".md", ".csv", ".tex"):
            (folder / f"{name}{suffix}").unlink(missing_ok=True)
    atomic_write_text(manifest, "".join(f"{name}\n" for name in written))


def write_report(out, profile):
    """Tables and summary.md from out/eval's records; returns the summary's Markdown ("" without records)."""
    out = Path(out)
    copy_configs(out)
    files = sorted((out / "eval").glob(SUMMARY_GLOB))
    if not files:
        return ""
    try:
        summaries, outcomes = load_summaries(files), load_outcomes(files)
        ours, paper = all_tables(summaries, profile.policy_profile, outcomes)
    except RecordError as e:
        raise ValueError(f"{out}: {e}") from None
    written = [t.name for t in ours + paper]
    write_tables(ours + paper, out / "tables")
    (out / "plots").mkdir(exist_ok=True)
    evaluated = {m for m, p in summaries if p == profile.policy_profile}  # the SR bars: every method evaluated
    plot_success_rates(main_table(summaries, profile.policy_profile,
                                  methods=[m for m in all_rows(evaluated) if m in evaluated]),
                       out / "plots" / "success_rates.png")
    for task in ("wipe-id", "wipe-ood"):
        by_method = {m: tasks[task] for (m, p), tasks in summaries.items() if task in tasks and p == profile.policy_profile}
        if any("histograms" in r for r in by_method.values()):
            plot_force_histograms(by_method, task, out / "plots" / f"normal_force_{task}.png")
    parts = [f"# phaforce-bench run, profile `{profile.name}`\n", "## This benchmark (simulation)\n"]
    parts += [f"{t.caption}\n\n{to_markdown(t)}\n" for t in ours]
    parts += ["## The paper (real robot), for comparison\n"] + [f"{t.caption}\n\n{to_markdown(t)}\n" for t in paper]
    for param, table in sweep_tables(out, profile):
        write_tables([table], out / "tables")
        written.append(table.name)
        plot_sweep(table, param, out / "plots" / f"{table.name}.png")
        parts += [f"## Sweep: {table.caption}\n\n{to_markdown(table)}\n"]
    _remove_stale_tables(out / "tables", written)
    text = "\n".join(parts)
    atomic_write_text(out / "summary.md", text)
    return text
