"""An evaluation's summary file: its name, its format, and the one reader of it.

    <name>.jsonl            one line per trial (phaforce_bench.core.scoring.score_trial's row + "run")
    <name>.summary.json     {**header, "run": run record, "results": summarise(rows, spec)}, keys sorted

`results` (what the tables, the leaderboard and the plots read):

    task, trials, successes, success_rate, wilson95 [lo, hi]   the success rate and its 95 % Wilson interval
    metrics                    {name: mean over the trials (NaN-skipping)} of the task's episode metrics
    failures_by_phase_reached  {phase: failed trials whose furthest phase it was}, phases with none left out
    per_seed                   (cells pooled over training seeds only: tables.load_summaries, pool_train_seeds)
                               [{train_seed, successes, trials}], the counts above summed, the metrics averaged
    successes_at_end           trials whose success condition held at their last step (with --no-early-stop: the
                               count before protocol v3; with the early stop, the successes)
    histograms                 {name: {"edges", "counts"}}: the trials' per-step histograms summed (tasks with any)
    failure_modes              {mode: failed trials of that mode} (tasks that classify their failures)
    funnel                     {milestone: trials that reached it} in the task's order (TaskSpec.funnel; records
                               made before the funnel lack it)

The header is the command's record (date, command, machine) and sits beside "run" and "results". Files written
before a key existed lack it: readers take `results.get(...)` for the optional ones.
"""

import json
from pathlib import Path

import numpy as np

from phaforce_bench.lib.stats import wilson_interval
from phaforce_bench.core.versions import comparable_versions
from phaforce_bench.lib.version import recorded_version

SUMMARY_SUFFIX = ".summary.json"
TRIALS_SUFFIX = ".jsonl"
SUMMARY_GLOB = f"eval_*{SUMMARY_SUFFIX}"  # what a results folder's eval summaries are called
RUN, RESULTS = "run", "results"  # the summary file's record of the run, and its results


class RecordError(ValueError):
    """A summary file that cannot be read into a table (named, with what was expected)."""


def summary_path(jsonl):
    """<name>.summary.json beside the trials file <name>.jsonl."""
    return Path(jsonl).with_suffix(SUMMARY_SUFFIX)


def trials_path(summary):
    """<name>.jsonl beside the summary file <name>.summary.json: its per-trial lines."""
    summary = Path(summary)
    return summary.with_name(summary.name.replace(SUMMARY_SUFFIX, TRIALS_SUFFIX))


def summarise(rows, spec):
    """The `results` of an evaluation's trial rows (score_trial's, in trial order) on `spec`."""
    trials = len(rows)
    k = sum(r["success"] for r in rows)
    lo, hi = wilson_interval(k, trials)
    failed_in = {p: sum(1 for r in rows if not r["success"] and r["phase_reached"] == p) for p in spec.phase_names}
    summary = {"task": spec.name, "trials": trials, "successes": k, "success_rate": k / trials, "wilson95": [lo, hi],
               "metrics": {m: float(np.nanmean([r["metrics"][m] for r in rows])) for m in rows[0]["metrics"]},
               "failures_by_phase_reached": {p: n for p, n in failed_in.items() if n}}
    if all("success_at_end" in r for r in rows):  # the count before protocol v3: the state at the episode's end
        summary["successes_at_end"] = sum(bool(r["success_at_end"]) for r in rows)
    if spec.histograms:  # the trials' per-step distributions, summed (e.g. F_n while wiping)
        summary["histograms"] = {name: {"edges": list(edges), "counts": np.sum(
            [r["histograms"][name] for r in rows], axis=0).astype(int).tolist()} for name, edges in spec.histograms.items()}
    if spec.failure_modes:  # the task's own classification of its failed trials (e.g. the plug-in modes)
        summary["failure_modes"] = {m: sum(1 for r in rows if r["failure_mode"] == m) for m in spec.failure_modes}
    if spec.funnel and all("funnel" in r for r in rows):  # how far the trials got (resumed rows may predate it)
        summary["funnel"] = {m.name: sum(r["funnel"].get(m.name) is not None for r in rows) for m in spec.funnel}
    return summary


def summary_record(results, run, header=None):
    """What the summary file holds: the header's keys, the run record and the results."""
    return {**(header or {}), RUN: run, RESULTS: results}


def _is_int(x):
    return isinstance(x, int) and not isinstance(x, bool)


def _got(x):
    return f"{x!r} (a {type(x).__name__})"


def trial_row(trials, n, line):
    """Line `n` of the trials file as a trial row: a JSON object with bool success, int seed and (where present) a
    run record; else RecordError naming the file, the line and the field."""
    where = f"{trials}: line {n}"
    try:
        row = json.loads(line)
    except json.JSONDecodeError as e:
        raise RecordError(f"{where}: not a JSON line ({e})") from None
    if not isinstance(row, dict):
        raise RecordError(f"{where}: {row!r} is not a trial; expected a JSON object")
    if not isinstance(row.get("success"), bool):
        raise RecordError(f"{where}: success is {repr(row['success']) if 'success' in row else 'missing'}; "
                          f"expected true or false")
    if not isinstance(row.get("seed"), int) or isinstance(row["seed"], bool):
        raise RecordError(f"{where}: seed is {repr(row['seed']) if 'seed' in row else 'missing'}; expected an integer")
    if "run" in row:
        check_run(where, row["run"])
    return row


def read_trials(path):
    """The trial rows of a per-trial JSONL file (<name>.jsonl), each checked by trial_row; blank lines skipped.
    RecordError naming the file if it cannot be read."""
    try:
        lines = Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise RecordError(f"{path}: not readable per-trial JSONL ({e})") from None
    return [trial_row(path, n, line) for n, line in enumerate(lines, 1) if line.strip()]


def check_run(where, run):
    """`run` is a run record (a dict with a string method and task), else RecordError naming `where`."""
    if not isinstance(run, dict):
        raise RecordError(f"{where}: {RUN} is {_got(run)}; expected a run record (an object)")
    for key in ("method", "task"):
        if not isinstance(run.get(key), str) or not run[key]:
            raise RecordError(f"{where}: {RUN}.{key} is {_got(run.get(key)) if key in run else 'missing'}; "
                              f"expected the {key}'s name (a string)")


def check_results(where, results):
    """`results` holds int trials >= 1 and int 0 <= successes <= trials, else RecordError naming `where`."""
    if not isinstance(results, dict):
        raise RecordError(f"{where}: {RESULTS} is {_got(results)}; expected the results (an object)")
    trials, successes = results.get("trials"), results.get("successes")
    if not _is_int(trials) or trials < 1:
        raise RecordError(f"{where}: {RESULTS}.trials is {_got(trials) if 'trials' in results else 'missing'}; "
                          f"expected an integer >= 1")
    if not _is_int(successes) or not 0 <= successes <= trials:
        raise RecordError(f"{where}: {RESULTS}.successes is "
                          f"{_got(successes) if 'successes' in results else 'missing'}; expected an integer from 0 "
                          f"to trials ({trials})")


def read_summary(path):
    """(run record, results) of a summary file; RecordError naming the file, and the field and what was expected,
    if it is not one (check_run, check_results)."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RecordError(f"{path}: not a readable summary JSON ({e})") from None
    if not isinstance(record, dict) or RUN not in record or RESULTS not in record:
        raise RecordError(f"{path}: no run record (written before records existed): re-run the evaluation")
    check_run(path, record[RUN])
    check_results(path, record[RESULTS])
    return record[RUN], record[RESULTS]


def train_seed(run):
    """The training seed of a run record's policy (its config's seed); None in records made before it was kept."""
    return run.get("train_seed")


def seed_order(seed):
    """Sort key of training seeds: in order, a record's unknown seed (None) last."""
    return (seed is None, seed)


def _sum_counts(dicts):
    out = {}
    for d in dicts:
        for k, v in d.items():
            out[k] = out.get(k, 0) + v
    return out


def pool_train_seeds(per_seed):
    """The results of one (method, task) cell evaluated once per training seed, {train_seed: results}, as one results
    dict: trials, successes and the per-trial counts (failures by phase, failure modes, histograms, successes at
    the end) summed, each metric the mean over the seeds, and "per_seed": [{"train_seed", "successes", "trials"}]
    in seed order. One seed: its results unchanged (no "per_seed")."""
    if len(per_seed) == 1:
        return next(iter(per_seed.values()))
    seeds = sorted(per_seed, key=seed_order)
    rows = [per_seed[s] for s in seeds]
    trials, successes = sum(r["trials"] for r in rows), sum(r["successes"] for r in rows)
    names = sorted({m for r in rows for m in r.get("metrics", {})})
    pooled = {"task": rows[0].get("task"), "trials": trials, "successes": successes, "success_rate": successes / trials,
              "wilson95": list(wilson_interval(successes, trials)),
              "metrics": {m: float(np.nanmean([r["metrics"].get(m, np.nan) for r in rows])) for m in names},
              "failures_by_phase_reached": _sum_counts(r.get("failures_by_phase_reached", {}) for r in rows),
              "per_seed": [{"train_seed": s, "successes": r["successes"], "trials": r["trials"]}
                           for s, r in zip(seeds, rows)]}
    for key in ("failure_modes", "funnel"):
        if all(key in r for r in rows):
            pooled[key] = _sum_counts(r[key] for r in rows)
    if all("successes_at_end" in r for r in rows):
        pooled["successes_at_end"] = sum(r["successes_at_end"] for r in rows)
    if all("histograms" in r for r in rows):
        pooled["histograms"] = {name: {"edges": h["edges"], "counts": np.sum(
            [r["histograms"][name]["counts"] for r in rows], axis=0).astype(int).tolist()}
            for name, h in rows[0]["histograms"].items()}
    return pooled


def seed_rates(results):
    """The success rate (%) of each training seed of a results dict (one entry for a single training run)."""
    per = results.get("per_seed") or [results]
    return [100 * r["successes"] / r["trials"] for r in per]


def recorded_protocol(run):
    """How a run record's trials ended and were counted, in words: protocol v3's early stop at held success, or the
    state at the horizon (records before v3 carry no protocol; --no-early-stop)."""
    protocol = run.get("protocol") or {}
    if not protocol.get("early_stop"):
        return "the state at the horizon"
    return f"success held {protocol['success_hold_steps']} steps, ending the episode"


def check_versions(records):
    """The same version of each task and of the executor, and the same protocol, across `records` [(path, run,
    results)] (executor_version 1: records before it existed), else RecordError naming the two files that differ."""
    for key, label in (("task_version", "task"), ("executor_version", "executor"), ("protocol", "protocol")):
        seen = {}
        for path, run, _ in records:
            what = run["task"] if key == "task_version" else label
            if key == "protocol":
                versions, shown = {recorded_protocol(run)}, recorded_protocol(run)
            else:  # compared by the versions each is comparable under, named as recorded
                versions, shown = comparable_versions(run, key), recorded_version(run, key)
            first = seen.setdefault(what, [versions, shown, path])
            first[0] = first[0] & versions  # what every record so far compares under
            if not first[0]:
                if key == "protocol":
                    raise RecordError(f"cannot merge: the trials counted {first[1]} in {first[2]} and {shown} in "
                                      f"{path}; results of different protocols do not compare")
                raise RecordError(f"cannot merge: {label} {what!r} is version {first[1]} in {first[2]} and version "
                                  f"{shown} in {path}; results of different versions do not compare")


def success_percent(results):
    """The results' success rate in % of the trials: over several training seeds, the mean of theirs."""
    rates = seed_rates(results)
    return sum(rates) / len(rates)
