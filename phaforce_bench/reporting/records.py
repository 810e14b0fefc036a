"""The evaluation records a table is built from: the summaries, the per-trial outcomes beside them, and the files
that a folder or a list of paths names.

    summaries = load_summaries(summary_files(["results/cpu/eval"]))   # {(method, profile): {task: results}}
    outcomes = load_outcomes(summary_files(["results/cpu/eval"]))     # what a paired comparison needs
"""

from pathlib import Path

from phaforce_bench.reporting.summary import (SUMMARY_GLOB, RecordError, check_versions, pool_train_seeds,
                                              read_summary, read_trials, train_seed, trials_path)


def load_summaries(paths):
    """{(method, profile): {task: results}} of `eval` summary files, a cell evaluated once per training seed pooled
    into one results dict (summary.pool_train_seeds: "per_seed"); a second evaluation of one (method, profile, task,
    training seed), a summary without a run record, or records of different task or executor versions or protocols
    (check_versions) is an error naming the file."""
    cells, records = {}, []
    for path in sorted(Path(p) for p in paths):
        run, results = read_summary(path)
        records.append((path, run, results))
        key, seed = (run["method"], run.get("profile") or "?"), train_seed(run)
        per_seed = cells.setdefault(key, {}).setdefault(run["task"], {})
        if seed in per_seed:
            raise RecordError(f"{path}: a second evaluation of {key[0]} ({key[1]}) on {run['task']}"
                              + (f" with training seed {seed}" if seed is not None else ""))
        per_seed[seed] = results
    check_versions(records)
    return {key: {task: pool_train_seeds(per_seed) for task, per_seed in by_task.items()}
            for key, by_task in cells.items()}


def load_outcomes(paths):
    """{(method, profile): {task: {train_seed: {seed: success}}}} from the per-trial JSONL beside each summary file
    (<name>.jsonl next to <name>.summary.json): what a paired comparison needs (train_seed None in records made
    before it was kept). A summary copied without its trials has no pairs ("-" in the paired table); trials that
    cannot be read, or a line that is not a trial (summary.trial_row), are an error naming the file and the line."""
    out = {}
    for path in sorted(Path(p) for p in paths):
        trials = trials_path(path)
        if not trials.exists():
            continue
        rows = [r for r in read_trials(trials) if "run" in r]  # lines written before run records existed: no pairs
        if not rows:
            continue
        run = rows[0]["run"]
        out.setdefault((run["method"], run.get("profile") or "?"), {}).setdefault(run["task"], {})[train_seed(run)] = \
            {r["seed"]: bool(r["success"]) for r in rows}
    return out


def cells_by_method(summaries, profile=None):
    """method -> {task: results}, for one profile (the only one present if None; several are an error)."""
    profiles = sorted({p for _, p in summaries})
    if profile is None and len(profiles) > 1:
        raise RecordError(f"summaries of several profiles {profiles}: name the one to tabulate")
    profile = profile or (profiles[0] if profiles else None)
    return {m: by_task for (m, p), by_task in summaries.items() if p == profile}


def summary_files(paths):
    """The eval summaries named by `paths`: files as given, folders' eval_*.summary.json (not recursive), a run's
    folder's (one holding eval/) those of its eval/."""
    files = []
    for path in map(Path, paths):
        if path.is_dir():
            files += sorted((path / "eval" if (path / "eval").is_dir() else path).glob(SUMMARY_GLOB))
        elif path.exists():
            files.append(path)
        else:
            raise RecordError(f"{path}: no such summary file or results folder")
    if not files:
        raise RecordError(f"no {SUMMARY_GLOB} in {[str(p) for p in paths]}")
    return files
