"""An evaluation's summary file: its name, its format, and the one reader of it.

    <name>.jsonl            one line per trial (phaforce_bench.core.scoring.score_trial's row + "run")
    <name>.summary.json     {**header, "run": run record, "results": summarise(rows, spec)}, keys sorted

`results` (what the tables, the leaderboard and the plots read):

    task, trials, successes, success_rate, wilson95 [lo, hi]   the success rate and its 95 % Wilson interval
    metrics                    {name: mean over the trials (NaN-skipping)} of the task's episode metrics
    failures_by_phase_reached  {phase: failed trials whose furthest phase it was}, phases with none left out
    histograms                 {name: {"edges", "counts"}}: the trials' per-step histograms summed (tasks with any)
    failure_modes              {mode: failed trials of that mode} (tasks that classify their failures)

The header is the command's record (date, command, machine) and sits beside "run" and "results". Files written
before a key existed lack it: readers take `results.get(...)` for the optional ones.
"""

import json
from pathlib import Path

import numpy as np

from phaforce_bench.lib.stats import wilson_interval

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
    if spec.histograms:  # the trials' per-step distributions, summed (e.g. F_n while wiping)
        summary["histograms"] = {name: {"edges": list(edges), "counts": np.sum(
            [r["histograms"][name] for r in rows], axis=0).astype(int).tolist()} for name, edges in spec.histograms.items()}
    if spec.failure_modes:  # the task's own classification of its failed trials (e.g. the plug-in modes)
        summary["failure_modes"] = {m: sum(1 for r in rows if r["failure_mode"] == m) for m in spec.failure_modes}
    return summary


def summary_record(results, run, header=None):
    """What the summary file holds: the header's keys, the run record and the results."""
    return {**(header or {}), RUN: run, RESULTS: results}


def read_summary(path):
    """(run record, results) of a summary file; RecordError naming the file if it is not one."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise RecordError(f"{path}: not a readable summary JSON ({e})") from None
    if not isinstance(record, dict) or RUN not in record or RESULTS not in record:
        raise RecordError(f"{path}: no run record (written before records existed): re-run the evaluation")
    return record[RUN], record[RESULTS]


def success_percent(results):
    """The results' success rate in % of the trials."""
    return 100 * results["successes"] / results["trials"]
