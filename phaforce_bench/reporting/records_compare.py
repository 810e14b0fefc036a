"""Two sets of evaluation records held against each other: trial by trial (the reproducibility check of a rerun) and
as a paired comparison of two methods on the same seeds (McNemar's exact test). `phaforce-bench diag compare-records`
and `phaforce-bench diag paired` print these tables."""

from pathlib import Path

from phaforce_bench.lib.stats import mcnemar_exact
from phaforce_bench.reporting.summary import RecordError, read_trials
from phaforce_bench.reporting.tables import load_outcomes, paired_counts

DEFAULT_TASKS = ("charger", "usb", "drawer", "wipe-id", "wipe-ood")


def load_trials(path):
    """{seed: (success, metrics)} of one per-trial eval JSONL; load_outcomes keeps only success, this compares
    metrics too. A line that is not a trial is an error naming the file and the line (summary.read_trials)."""
    return {r["seed"]: (r["success"], r.get("metrics", {})) for r in read_trials(path)}


def _same(x, y):
    return x == y or (x != x and y != y)


def compare_records(a_dir, b_dir):
    """(Markdown table, number of record pairs that differ) for every eval_<method>_<task>.jsonl present in both
    folders: the seeds in common, how many trials agree exactly (success and every metric both records have; a
    metric added to the task since one of them was written, e.g. the plug-in tasks' success_once, is named, not
    compared), and the first seed that differs."""
    for folder in (a_dir, b_dir):
        if not Path(folder).is_dir():
            raise RecordError(f"{folder}: no such results folder")
    lines = ["| records | seeds in common | identical trials | first seed that differs | metrics in one only |",
             "|---|---|---|---|---|"]
    differs = 0
    for a in sorted(Path(a_dir).glob("eval_*.jsonl")):
        b = Path(b_dir) / a.name
        if not b.exists():
            continue
        ta, tb = load_trials(a), load_trials(b)
        common = sorted(set(ta) & set(tb))
        keys = {s: set(ta[s][1]) & set(tb[s][1]) for s in common}
        only = sorted({k for s in common for k in set(ta[s][1]) ^ set(tb[s][1])})

        def agree(s):  # NaN (a metric without a defined value, e.g. F_n of a trial that never wipes) equals NaN
            return ta[s][0] == tb[s][0] and all(_same(ta[s][1][k], tb[s][1][k]) for k in keys[s])

        same = [s for s in common if agree(s)]
        first = next((s for s in common if not agree(s)), None)
        differs += first is not None
        name = a.name.removeprefix("eval_").removesuffix(".jsonl")
        lines.append(f"| {name} | {len(common)} | {len(same)} | {'-' if first is None else first} | "
                     f"{', '.join(only) or '-'} |")
    return "\n".join(lines), differs


def method_outcomes(results, method, task):
    """{seed: success} of `method` on `task` from <results>/eval_<method>_<task>.jsonl, or None where there is none;
    "folder/name" reads <results>/folder/eval_<name>_<task>.jsonl (e.g. diagnostics/slow_learned_fast_uniform)."""
    folder, _, name = method.rpartition("/")
    trials = Path(results) / folder / f"eval_{name}_{task}.jsonl"
    if not trials.exists():
        return None
    # load_outcomes reads the trials beside a summary path (and is keyed by the run record, not the file name)
    by_run = load_outcomes([trials.with_name(f"eval_{name}_{task}.summary.json")])
    return next((outcomes for by_method in by_run.values() for by_seed in by_method.values()
                 for outcomes in by_seed.values()), None)


def paired_markdown(results, a, b, tasks=DEFAULT_TASKS):
    """Per task where both `a` and `b` have records: their successes, the trials only one of them solved and McNemar's
    exact two-sided p (phaforce_bench.lib.stats.mcnemar_exact); "" where no task has both. A pair evaluated on
    different seeds is an error (not a paired comparison)."""
    rows = []
    for task in tasks:
        oa, ob = method_outcomes(results, a, task), method_outcomes(results, b, task)
        if oa is None or ob is None:
            continue
        only_a, only_b = paired_counts({0: oa}, {0: ob}, f"{a} and {b} on {task}")  # one file, one training each
        rows.append(f"| {task} | {sum(oa.values())}/{len(oa)} | {sum(ob.values())}/{len(ob)} | {only_a} | {only_b} "
                    f"| {mcnemar_exact(only_a, only_b):.3f} |")
    if not rows:
        return ""
    return (f"| task | {a} | {b} | only {a} | only {b} | McNemar exact p |\n|---|---|---|---|---|---|\n"
            + "\n".join(rows))
