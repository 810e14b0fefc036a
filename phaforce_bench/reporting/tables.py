"""The paper's tables built from evaluation records, in Markdown, CSV and LaTeX (booktabs).

    summaries = load_summaries(Path("results").glob("eval_*.summary.json"))
    table = main_table(summaries)                # Table "main": SR per task and the average
    print(to_markdown(table)); to_csv(table); to_latex(table)
    wiping_table(summaries, "wipe-ood"), ablation_table(summaries)
    paper_main_table(), paper_wiping_table("wipe-ood"), paper_ablation_table()   # the paper's, laid out alike

Every cell comes from a summary's record (`phaforce-bench eval`'s <name>.summary.json: the run record names the
method, profile and task); the paper's numbers (phaforce_bench.reporting.paper_results) are separate tables, never mixed in.
A table's rows are the methods in its records, each under the label, in the order and in the tables its Policy class
declares (label, table_order, tables; found through the registry, so an outside method is a row like the project's).
Success-rate cells carry the 95 % Wilson interval in Markdown and CSV (20 trials make them wide); LaTeX, like the
paper, prints the rate alone.
"""

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

from phaforce_bench.reporting import paper_results
from phaforce_bench.reporting.summary import (SUMMARY_GLOB, RecordError, check_versions, pool_train_seeds,
                                              read_summary, read_trials, seed_order, seed_rates, train_seed,
                                              trials_path)
from phaforce_bench.lib.stats import kendall_tau_b, mcnemar_exact, wilson_interval

TASKS = paper_results.TASK_COLUMNS
TASK_LABELS = {"charger": "Charger", "usb": "USB", "drawer": "Drawer", "wipe-id": "Wipe-ID", "wipe-ood": "Wipe-OOD"}
MISSING = "-"


@dataclass
class Table:
    """A table in two forms: `cells` as printed (Markdown / LaTeX) and `values` as numbers for CSV.

    values: one dict per row, column key -> number, string or None (the CSV's columns are `csv_columns`)."""

    name: str
    caption: str
    header: list
    cells: list = field(default_factory=list)
    values: list = field(default_factory=list)
    csv_columns: list = field(default_factory=list)

    def add(self, markdown, values, latex=None):
        self.cells.append({"markdown": markdown, "latex": markdown if latex is None else latex})
        self.values.append(values)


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


def _by_method(summaries, profile=None):
    """method -> {task: results}, for one profile (the only one present if None; several are an error)."""
    profiles = sorted({p for _, p in summaries})
    if profile is None and len(profiles) > 1:
        raise RecordError(f"summaries of several profiles {profiles}: name the one to tabulate")
    profile = profile or (profiles[0] if profiles else None)
    return {m: by_task for (m, p), by_task in summaries.items() if p == profile}


def _method_class(method):
    """The registered Policy subclass called `method`, or None: a record outlives its method's registration."""
    from phaforce_bench.core.registry import method_class

    try:
        return method_class(method)
    except ValueError:
        return None


def method_label(method):
    """The row label the method declares (Policy.label); a method no longer registered shows its name."""
    cls = _method_class(method)
    return cls.label if cls is not None else method


def method_tables(method):
    """The paper's tables that list the method's row (Policy.tables); an unregistered one's: the default."""
    cls = _method_class(method)
    if cls is None:
        from phaforce_bench.core.policy.base import Policy

        cls = Policy
    return cls.tables


def _row_key(method):
    """The declared table_order (the project's methods, in the paper's order), then every other method by name."""
    order = getattr(_method_class(method), "table_order", None)
    return (order is None, order or 0, method)


def table_rows(methods, table):
    """The methods among `methods` whose row `table` ("main", "wiping", "ablation") lists, in row order."""
    return sorted((m for m in methods if table in method_tables(m)), key=_row_key)


def _sr(results):
    """(display cell, LaTeX cell, CSV values) of a results dict's success rate: one training run's with its 95 %
    Wilson interval over the trials; several training seeds' mean with their range (min-max)."""
    k, n = results["successes"], results["trials"]
    rates = seed_rates(results)
    if len(rates) > 1:
        mean, lo, hi = sum(rates) / len(rates), min(rates), max(rates)
        return (f"{mean:.0f} ({lo:.0f}-{hi:.0f})", f"{mean:.0f}",
                {"sr": mean, "sr_lo": None, "sr_hi": None, "successes": k, "trials": n, "seeds": len(rates),
                 "sr_min": lo, "sr_max": hi})
    lo, hi = wilson_interval(k, n)
    return (f"{100 * k / n:.0f} [{100 * lo:.0f}, {100 * hi:.0f}]", f"{100 * k / n:.0f}",
            {"sr": 100 * k / n, "sr_lo": 100 * lo, "sr_hi": 100 * hi, "successes": k, "trials": n, "seeds": 1,
             "sr_min": 100 * k / n, "sr_max": 100 * k / n})


RATE_KEYS = ("sr", "sr_lo", "sr_hi", "successes", "trials", "seeds", "sr_min", "sr_max")
SEEDS_NOTE = ("; a cell of several training seeds: their mean (min-max), and the row's seed count by the method")


def _seed_counts(by_task, tasks):
    return sorted({len(seed_rates(by_task[t])) for t in tasks if t in by_task})


def row_label(method, by_task, tasks, seeded):
    """The method's label, with its training-seed count where the table has cells of several (`seeded`):
    "PhaForce (3 seeds)", "RDP (1 seed)"."""
    label = method_label(method)
    counts = _seed_counts(by_task, tasks)
    if not seeded or not counts:
        return label
    n = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    return f"{label} ({n} seed{'' if n == '1' else 's'})"


def has_seeds(by_method, tasks):
    """Whether any cell of `tasks` pools several training seeds."""
    return any(len(seed_rates(r[t])) > 1 for r in by_method.values() for t in tasks if t in r)


def _rate_cells(method, by_task, tasks, values, seeded=False):
    """The method's label (with its seed count if `seeded`) and its success-rate cell on each of `tasks` ("-" where
    not evaluated), in Markdown and LaTeX; fills values[f"{task}_{key}"]. Returns (markdown cells, LaTeX cells, the
    rates present)."""
    label = row_label(method, by_task, tasks, seeded)
    row, latex, rates = [label], [label], []
    for t in tasks:
        cell = tex = MISSING
        if t in by_task:
            cell, tex, v = _sr(by_task[t])
            rates.append(v["sr"])
            values.update({f"{t}_{k}": x for k, x in v.items()})
        row.append(cell)
        latex.append(tex)
    return row, latex, rates


def all_rows(methods):
    """Rows of the tables that list every evaluated method (failure modes, paired comparisons, sweeps, the SR
    bars): the main table's rows among `methods`, then the others (PhaForce's variants), each in row order."""
    main = table_rows(methods, "main")
    return main + sorted(set(methods) - set(main), key=_row_key)


def main_table(summaries, profile=None, methods=None, name="main", what="Success rate (%) per task"):
    """The paper's Table "main": success rate (%) per task and the average (over the five tasks, "-" if one is
    missing), with the Wilson interval in brackets; one row per evaluated method that declares "main" in its
    Policy.tables. With the ablation rows as `methods` and another name: the same layout for PhaForce's variants
    on every task they were evaluated on (table "variants")."""
    by_method = _by_method(summaries, profile)
    methods = table_rows(by_method, "main") if methods is None else list(methods)
    counts = sorted({p["trials"] for m in methods for r in by_method.get(m, {}).values()
                     for p in (r.get("per_seed") or [r])})
    trials = f"{counts[0]} trials each" if len(counts) == 1 else "trials per cell as recorded"
    seeded = has_seeds({m: by_method.get(m, {}) for m in methods}, TASKS)
    table = Table(name, f"{what}, {trials}; [95 % Wilson interval]"
                  f"{SEEDS_NOTE if seeded else '; each cell one training run (1 seed)'}.",
                  ["Method"] + [TASK_LABELS[t] for t in TASKS] + ["Avg"],
                  csv_columns=["method"] + [f"{t}_{k}" for t in TASKS for k in RATE_KEYS] + ["avg_sr"])
    for method in methods:
        values = {"method": method}
        row, latex, rates = _rate_cells(method, by_method.get(method, {}), TASKS, values, seeded)
        avg = sum(rates) / len(rates) if len(rates) == len(TASKS) else None
        values["avg_sr"] = avg
        cell = f"{avg:.0f}" if avg is not None else MISSING
        table.add(row + [cell], values, latex + [cell])
    return table


def _ranks(rates):
    """method -> its rank (1 = highest success rate; ties share the better rank) among `rates` (method -> SR)."""
    return {m: 1 + sum(other > r for other in rates.values()) for m, r in rates.items()}


def change_table(before, after, labels=("before", "after"), profile=None):
    """What changed between two sets of records of the same study (e.g. protocol v2 against v3): per method and task
    evaluated in both, the success rate in each (one training run's with its Wilson interval, several seeds' mean
    with their range), the change in points, and the method's rank among the methods the task has in both (so a
    change of ranking shows). before / after: load_summaries of each set."""
    b, a = _by_method(before, profile), _by_method(after, profile)
    methods = all_rows(set(a) & set(b))
    seeded = has_seeds({m: a[m] for m in methods}, TASKS) or has_seeds({m: b[m] for m in methods}, TASKS)
    table = Table("change", f"Success rate (%) per method and task, {labels[0]} against {labels[1]} (the methods and "
                            f"tasks both evaluate); rank: among those methods on that task (1 = best)"
                            f"{SEEDS_NOTE if seeded else ''}.",
                  ["Method", "Task", labels[0], labels[1], "change (points)", f"rank {labels[0]} -> {labels[1]}"],
                  csv_columns=["method", "task", "sr_before", "seeds_before", "sr_after", "seeds_after", "change",
                               "rank_before", "rank_after"])
    for task in TASKS:
        cells = {m: (_sr(b[m][task]), _sr(a[m][task])) for m in methods if task in a[m] and task in b[m]}
        rank_b = _ranks({m: vb["sr"] for m, ((_, _, vb), _) in cells.items()})
        rank_a = _ranks({m: va["sr"] for m, (_, (_, _, va)) in cells.items()})
        for m, ((cell_b, _, vb), (cell_a, _, va)) in cells.items():
            label = row_label(m, a[m], [task], seeded)
            table.add([label, TASK_LABELS[task], cell_b, cell_a, f"{va['sr'] - vb['sr']:+.0f}",
                       f"{rank_b[m]} -> {rank_a[m]}"],
                      {"method": m, "task": task, "sr_before": vb["sr"], "seeds_before": vb["seeds"],
                       "sr_after": va["sr"], "seeds_after": va["seeds"], "change": va["sr"] - vb["sr"],
                       "rank_before": rank_b[m], "rank_after": rank_a[m]})
    return table


def _wiping_cells(sr, score, force, over, under):
    """The paper prints score and under-pressure as "--" where no trial succeeded."""
    def num(x, fmt):
        return MISSING if x is None else fmt.format(x)
    def pct(x):  # 0.22 % stays 0.22 %, 21.5 % prints 21.5 %
        return MISSING if x is None else f"{x:.2f}%" if x < 1 else f"{x:.1f}%"
    failed = sr == 0
    return [num(force, "{:.1f}"), pct(over), MISSING if failed else pct(under), MISSING if failed else num(score, "{:.2f}")]


def wiping_table(summaries, task, profile=None, methods=None):
    """The paper's wiping table for `task` (wipe-id / wipe-ood): SR, wiping score, mean F_n, over- and
    under-pressure ratios (score and under-pressure "-" where SR = 0, as the paper prints them)."""
    by_method = _by_method(summaries, profile)
    methods = table_rows(by_method, "wiping") if methods is None else list(methods)
    seeded = has_seeds({m: by_method.get(m, {}) for m in methods}, (task,))
    table = Table(f"wiping_{task}", f"{TASK_LABELS.get(task, task)}: success rate (%), wiping score, mean normal force "
                  f"F_n (N) and the share of wiping steps above 25 N (over) and below 2.5 N (under)"
                  f"{'; several training seeds: the SR their mean (min-max), the others the mean over them' if seeded else ''}.",
                  ["Method", "SR", "Score", "F_n (N)", "Over", "Under"],
                  csv_columns=["method", *RATE_KEYS, "wiping_score",
                               "mean_normal_force", "over_pressure_pct", "under_pressure_pct"])
    for method in methods:
        results = by_method.get(method, {}).get(task)
        if results is None:
            table.add([method_label(method)] + [MISSING] * 5, {"method": method})
            continue
        cell, tex, values = _sr(results)
        m = results["metrics"]
        over, under = 100 * m["over_pressure_ratio"], 100 * m["under_pressure_ratio"]
        force_c, over_c, under_c, score_c = _wiping_cells(values["sr"], m["wiping_score"], m["mean_normal_force"],
                                                          over, under)
        label = row_label(method, {task: results}, (task,), seeded)
        table.add([label, cell, score_c, force_c, over_c, under_c],
                  {"method": method, **values, "wiping_score": m["wiping_score"],
                   "mean_normal_force": m["mean_normal_force"], "over_pressure_pct": over, "under_pressure_pct": under},
                  [label, tex, score_c, force_c, over_c, under_c])
    return table


def ablation_table(summaries, profile=None):
    """The paper's Table "ablation": USB SR, Wipe-OOD SR and the Wipe-OOD wiping score of the variants."""
    by_method = _by_method(summaries, profile)
    table = Table("ablation", "Ablations: success rate (%) on USB and Wipe-OOD, and the Wipe-OOD wiping score.",
                  ["Method", "USB SR", "Wipe-OOD SR", "Wiping score"],
                  csv_columns=["method"] + [f"{t}_{k}" for t in ("usb", "wipe-ood") for k in RATE_KEYS]
                  + ["wipe-ood_wiping_score"])
    seeded = has_seeds({m: by_method.get(m, {}) for m in table_rows(by_method, "ablation")}, ("usb", "wipe-ood"))
    for method in table_rows(by_method, "ablation"):
        by_task, values = by_method.get(method, {}), {"method": method}
        row, latex, _ = _rate_cells(method, by_task, ("usb", "wipe-ood"), values, seeded)
        ood = by_task.get("wipe-ood")
        score = ood["metrics"]["wiping_score"] if ood and ood["successes"] else None
        values["wipe-ood_wiping_score"] = score
        cell = f"{score:.2f}" if score is not None else MISSING
        table.add(row + [cell], values, latex + [cell])
    return table


def _task_spec(task):
    """The registered TaskSpec called `task`, or None: a record outlives its task's registration."""
    from phaforce_bench.core.registry import get_task

    try:
        return get_task(task)
    except ValueError:
        return None


def funnel_tables(summaries, profile=None):
    """One table per task whose records hold a funnel (TaskSpec.funnel): per method, the trials (pooled over its
    training seeds) that reached each milestone, in the task's order, then the successes (the condition held
    0.5 s). Where a method's trials stop is where its counts drop."""
    by_method = _by_method(summaries, profile)
    tables = []
    for task in [t for t in TASKS] + sorted({t for r in by_method.values() for t in r} - set(TASKS)):
        methods = [m for m in all_rows(by_method) if "funnel" in by_method[m].get(task, {})]
        if not methods:
            continue
        seeded = has_seeds({m: by_method[m] for m in methods}, (task,))
        spec, recorded = _task_spec(task), {k for m in methods for k in by_method[m][task]["funnel"]}
        declared = [m.name for m in spec.funnel if m.name in recorded] if spec else []
        stages = declared + sorted(recorded - set(declared))
        described = {m.name: m.description for m in spec.funnel} if spec else {}
        table = Table(f"funnel_{task}", f"{TASK_LABELS.get(task, task)}: how far the trials got, trials (over the "
                      f"training seeds) that reached each milestone at some step, then the successes (held 0.5 s). "
                      + "; ".join(f"{k.replace('_', ' ')}: {described[k]}" for k in stages if described.get(k)) + ".",
                      ["Method", "Trials"] + [k.replace("_", " ") for k in stages] + ["Success"],
                      csv_columns=["method", "trials", *stages, "successes"])
        for method in methods:
            results = by_method[method][task]
            counts = [results["funnel"].get(k) for k in stages]
            values = {"method": method, "trials": results["trials"], **dict(zip(stages, counts)),
                      "successes": results["successes"]}
            table.add([row_label(method, {task: results}, (task,), seeded), str(results["trials"])]
                      + [MISSING if c is None else str(c) for c in counts] + [str(results["successes"])], values)
        tables.append(table)
    return tables


def rank_agreement_table(summaries, profile=None):
    """Kendall's tau-b between this benchmark's success rates and the paper's (Table "main",
    paper_results.MAIN) over the methods both evaluated: per task, and overall between the methods' average success
    rates over the tasks all of them were evaluated on (the main table's Avg where that is every task). Whether the
    simulation orders the methods as the real robot did; "-" with fewer than two methods."""
    by_method = _by_method(summaries, profile)
    methods = [m for m in table_rows(by_method, "main") if m in paper_results.MAIN]
    ours = {m: {t: _sr(r)[2]["sr"] for t, r in by_method[m].items() if t in TASKS} for m in methods}
    common = [t for t in TASKS if all(t in ours[m] for m in methods)] if methods else []
    table = Table("rank_agreement", "Rank agreement with the paper: Kendall's tau-b between this benchmark's success "
                  "rates (each cell's mean over its training seeds) and the paper's, over the methods both evaluated; "
                  "overall: their average success rates over the tasks all of them have (1 the same order, -1 "
                  "reversed).", ["Task", "Methods", "Kendall tau-b"], csv_columns=["task", "methods", "tau_b", "tasks"])
    rows = [(TASK_LABELS[t], t, [(ours[m][t], paper_results.MAIN[m][t]) for m in methods if t in ours[m]])
            for t in TASKS]
    rows.append(("Overall", "overall", [(sum(ours[m][t] for t in common) / len(common),
                                         sum(paper_results.MAIN[m][t] for t in common) / len(common))
                                        for m in methods] if common else []))
    for label, key, pairs in rows:
        tau = kendall_tau_b([p[0] for p in pairs], [p[1] for p in pairs]) if len(pairs) >= 2 else float("nan")
        tau = None if math.isnan(tau) else tau
        if key == "overall" and len(common) < len(TASKS):
            label = f"Overall ({', '.join(TASK_LABELS[t] for t in common)})"
        table.add([label, str(len(pairs)), MISSING if tau is None else f"{tau:+.2f}"],
                  {"task": key, "methods": len(pairs), "tau_b": tau,
                   "tasks": " ".join(common) if key == "overall" else key})
    return table


def _declared_order(task, modes):
    """`modes` in the order the task declares them (TaskSpec.failure_modes), then any others by name (all by name
    for a task this process does not know)."""
    spec = _task_spec(task)
    declared = [m for m in spec.failure_modes if m in modes] if spec else []
    return declared + sorted(set(modes) - set(declared))


def failure_mode_table(summaries, tasks=("charger", "usb"), profile=None):
    """Failed trials per failure mode (the task's own classification, e.g. robosuite_tasks/plug_in/metrics.py),
    one row per method, one column per (task, mode); "-" where a summary predates the classification."""
    by_method = _by_method(summaries, profile)
    recorded = {t: set() for t in tasks}
    for by_task in by_method.values():
        for t in tasks:
            recorded[t] |= set(by_task.get(t, {}).get("failure_modes", {}))
    columns = [(t, m) for t in tasks for m in _declared_order(t, recorded[t])]
    table = Table("failure_modes", "Failed trials by failure mode, classified from each trial's trajectory.",
                  ["Method"] + [f"{TASK_LABELS.get(t, t)}: {m.replace('_', ' ')}" for t, m in columns],
                  csv_columns=["method"] + [f"{t}_{m}" for t, m in columns])
    for method in all_rows(by_method):
        by_task, values, row = by_method.get(method, {}), {"method": method}, [method_label(method)]
        for t, m in columns:
            count = by_task.get(t, {}).get("failure_modes", {}).get(m)
            values[f"{t}_{m}"] = count
            row.append(MISSING if count is None else str(count))
        table.add(row, values)
    return table


def seated_table(summaries, tasks=("charger", "usb"), profile=None):
    """Plug-in trials counted as successes (protocol v3: seated and held for 0.5 s, which ends the trial; records made
    before v3 or with --no-early-stop: seated at the end of the episode) and seated at any step (`success_once`); the
    difference is the trials seated but not held (a touch of full depth, pushed back out, pulled out in a slip).
    "-" where a record predates the metric."""
    by_method = _by_method(summaries, profile)
    tasks = [t for t in tasks if any("success_once" in r.get(t, {}).get("metrics", {}) for r in by_method.values())]
    table = Table("seated", "Plug-in: trials seated and held for 0.5 s (the success rate's count) and seated at any "
                  "step; the difference was seated, but not held.",
                  ["Method"] + [f"{TASK_LABELS.get(t, t)}: {c}" for t in tasks for c in ("end", "any step", "lost")],
                  csv_columns=["method"] + [f"{t}_{c}" for t in tasks for c in ("end", "any_step", "lost", "trials")])
    for method in all_rows(by_method):
        values, row = {"method": method}, [method_label(method)]
        for t in tasks:
            results = by_method.get(method, {}).get(t)
            once = results["metrics"].get("success_once") if results else None
            if once is None:
                row += [MISSING] * 3
                continue
            end, n = results["successes"], results["trials"]
            any_step = round(once * n)
            values.update({f"{t}_end": end, f"{t}_any_step": any_step, f"{t}_lost": any_step - end, f"{t}_trials": n})
            row += [str(end), str(any_step), str(any_step - end)]
        table.add(row, values)
    return table


def paired_counts(a, b, names):
    """(trials only A solved, trials only B solved) of two evaluations {train_seed: {seed: success}} on the same trial
    seeds, pooled over the pairs of training seeds: A's k-th training (by seed) with B's k-th, for k up to the fewer
    of the two (each training enters one pair, so the pairs are independent trainings). `names` (e.g. "phaforce and
    dp on usb") says which in the error for evaluations on different trial seeds."""
    only_a = only_b = 0
    for sa, sb in zip(sorted(a, key=seed_order), sorted(b, key=seed_order)):
        x, y = a[sa], b[sb]
        if sorted(x) != sorted(y):
            raise RecordError(f"{names} were evaluated on different seeds ({len(x)} and {len(y)} trials): not a "
                              f"paired comparison")
        only_a += sum(x[s] and not y[s] for s in x)
        only_b += sum(y[s] and not x[s] for s in x)
    return only_a, only_b


def paired_table(outcomes, profile=None, reference="phaforce", tasks=TASKS):
    """`reference` against every other method on the seeds both were evaluated on, per task: the trials only the
    reference solved : only the other solved, and McNemar's exact two-sided p (phaforce_bench.lib.stats.mcnemar_exact).
    With several training seeds the discordant trials of the seed pairs (paired_counts: the k-th training of each)
    are pooled into one test. 20 trials tell few differences apart; this says which. "-" where either lacks the
    task; a pair evaluated on different seeds is an error (not a paired comparison)."""
    by_method = _by_method(outcomes, profile)
    ref = by_method.get(reference, {})
    table = Table(f"paired_{reference}", f"{method_label(reference)} against each method on the same seeds: trials only "
                  f"{method_label(reference)} solved : only the other solved, and McNemar's exact p (two-sided); over "
                  f"several training seeds, pooled over the pairs of the k-th trainings.",
                  ["Method"] + [TASK_LABELS.get(t, t) for t in tasks],
                  csv_columns=["method"] + [f"{t}_{k}" for t in tasks for k in ("only_reference", "only_method", "p")])
    for method in all_rows(by_method):
        if method == reference:
            continue
        row, values = [method_label(method)], {"method": method}
        for t in tasks:
            a, b = ref.get(t), by_method.get(method, {}).get(t)
            if a is None or b is None:
                row.append(MISSING)
                continue
            only_a, only_b = paired_counts(a, b, f"{reference} and {method} on {t}")
            p = mcnemar_exact(only_a, only_b)
            row.append(f"{only_a}:{only_b} (p {p:.2g})")
            values.update({f"{t}_only_reference": only_a, f"{t}_only_method": only_b, f"{t}_p": p})
        table.add(row, values)
    return table


def sweep_table(points, param, task, sources=None):
    """A sweep's curve as a table: one row per method, one column per value of `param`, each cell the success
    rate (%) and, on wiping, the mean F_n. points: {value: summaries (load_summaries) evaluated at that value};
    sources: {value: task} for the points that are a task's own evaluation (the caption names them)."""
    values = sorted(points)
    methods = []
    for summaries in points.values():
        methods += [m for (m, _), tasks in summaries.items() if task in tasks and m not in methods]
    same = "".join(f" At {param}={v:g} the cells are the {TASK_LABELS.get(t, t)} evaluations"
                   + (" themselves." if t == task else " (the same environment, trial for trial).")
                   for v, t in sorted((sources or {}).items()) if v in points)
    table = Table(f"sweep_{param}_{task}", f"{TASK_LABELS.get(task, task)} across {param}: success rate (%)"
                  + (" and mean F_n (N)" if task.startswith("wipe") else "") + " at each value." + same,
                  ["Method"] + [f"{param}={v:g}" for v in values],
                  csv_columns=["method"] + [f"{k}@{v:g}" for v in values for k in ("sr", "sr_lo", "sr_hi",
                                                                                 "mean_normal_force")])
    for method in all_rows(methods):
        row, values_row = [method_label(method)], {"method": method}
        for v in values:
            results = next((tasks[task] for (m, _), tasks in points[v].items() if m == method and task in tasks), None)
            if results is None:
                row.append(MISSING)
                continue
            cell, _, rate = _sr(results)
            force = results["metrics"].get("mean_normal_force")
            row.append(cell + (f" ({force:.1f} N)" if force is not None and force == force else ""))
            values_row.update({f"sr@{v:g}": rate["sr"], f"sr_lo@{v:g}": rate["sr_lo"], f"sr_hi@{v:g}": rate["sr_hi"],
                               f"mean_normal_force@{v:g}": force})
        table.add(row, values_row)
    return table


# ----------------------------------------------------------------------------------------------- the paper's
def _paper(name, caption, header, rows, csv_columns, values):
    table = Table(name, caption + " The paper's numbers (real robot), not this benchmark's.", header,
                  csv_columns=csv_columns)
    for row, v in zip(rows, values):
        table.add(row, v)
    return table


def paper_main_table():
    rows, values = [], []
    for method, sr in paper_results.MAIN.items():
        rows.append([method_label(method)] + [f"{sr[t]}" for t in TASKS] + [f"{sr['avg']}"])
        values.append({"method": method, **{f"{t}_sr": sr[t] for t in TASKS}, "avg_sr": sr["avg"]})
    return _paper("paper_main", "Success rate (%) per task.", ["Method"] + [TASK_LABELS[t] for t in TASKS] + ["Avg"],
                  rows, ["method"] + [f"{t}_sr" for t in TASKS] + ["avg_sr"], values)


def paper_wiping_table(task):
    rows, values = [], []
    for method, (sr, score, force, over, under) in paper_results.WIPING[task].items():
        force_c, over_c, under_c, score_c = _wiping_cells(sr, score, force, over, under)
        rows.append([method_label(method), f"{sr}", score_c, force_c, over_c, under_c])
        values.append({"method": method, "sr": sr, "wiping_score": score, "mean_normal_force": force,
                       "over_pressure_pct": over, "under_pressure_pct": under})
    return _paper(f"paper_wiping_{task}", f"{TASK_LABELS[task]}.", ["Method", "SR", "Score", "F_n (N)", "Over", "Under"],
                  rows, ["method", "sr", "wiping_score", "mean_normal_force", "over_pressure_pct",
                         "under_pressure_pct"], values)


def paper_ablation_table():
    rows, values = [], []
    for method, (usb, ood, score) in paper_results.ABLATION.items():
        rows.append([method_label(method), f"{usb}", f"{ood}", MISSING if score is None else f"{score:.2f}"])
        values.append({"method": method, "usb_sr": usb, "wipe-ood_sr": ood, "wipe-ood_wiping_score": score})
    return _paper("paper_ablation", "Ablations.", ["Method", "USB SR", "Wipe-OOD SR", "Wiping score"], rows,
                  ["method", "usb_sr", "wipe-ood_sr", "wipe-ood_wiping_score"], values)


# ------------------------------------------------------------------------------------------------ rendering
def to_markdown(table):
    lines = ["| " + " | ".join(table.header) + " |", "|" + "---|" * len(table.header)]
    lines += ["| " + " | ".join(row["markdown"]) + " |" for row in table.cells]
    return "\n".join(lines)


def to_csv(table):
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=table.csv_columns, extrasaction="raise", lineterminator="\n")
    writer.writeheader()
    for values in table.values:
        writer.writerow({k: ("" if v is None else v) for k, v in values.items()})
    return out.getvalue()


def _tex(text):
    for char in "&_#%":
        text = text.replace(char, "\\" + char)
    return text


def _tex_header(text):
    return r"$\overline{F_n}$ (N)" if text == "F_n (N)" else _tex(text)


def to_latex(table):
    """A booktabs tabular (\\toprule / \\midrule / \\bottomrule), first column left, the rest centred."""
    lines = [r"\begin{tabular}{l" + "c" * (len(table.header) - 1) + "}", r"\toprule",
             " & ".join(rf"\textbf{{{_tex_header(h)}}}" for h in table.header) + r" \\",
             r"\midrule"]
    lines += [" & ".join(_tex(c) for c in row["latex"]) + r" \\" for row in table.cells]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------- all of them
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


def has_numbers(table):
    """Whether any cell of the table holds a measured value (not only its row labels and "-")."""
    return any(v is not None for row in table.values for k, v in row.items() if k != "method") and \
        len(table.header) > 1


def without_empty_rows(table):
    """The table less the rows that hold no measurement (methods a narrowed run did not evaluate)."""
    keep = [i for i, v in enumerate(table.values) if any(x is not None for k, x in v.items() if k != "method")]
    if keep:
        table.cells = [table.cells[i] for i in keep]
        table.values = [table.values[i] for i in keep]
    return table


def all_tables(summaries, profile=None, outcomes=None):
    """(ours, the paper's): the simulation's tables that hold a measurement, and the paper's, in the paper's
    order (the main table always; rows of methods not evaluated are left out); then PhaForce's variants on every
    task they were evaluated on, the failure modes, the plug-in trials seated at the end and at any step, each task's
    funnel and, with `outcomes` (load_outcomes), PhaForce's paired comparisons; the rank agreement with the paper
    sits under the main table. A `profile` none of the summaries has is an error naming those they have."""
    present = sorted({p for _, p in summaries})
    if profile is not None and profile not in present:
        raise RecordError(f"no summaries of profile {profile!r}: the records hold {present}")
    variants = main_table(summaries, profile, methods=table_rows(_by_method(summaries, profile), "ablation"),
                          name="variants",
                          what="PhaForce and its variants: success rate (%) per task")
    ranks = rank_agreement_table(summaries, profile)
    ours = [main_table(summaries, profile)] + ([ranks] if any(v["tau_b"] is not None for v in ranks.values) else [])
    ours += [t for t in (wiping_table(summaries, "wipe-id", profile), wiping_table(summaries, "wipe-ood", profile),
                         ablation_table(summaries, profile), variants, failure_mode_table(summaries, profile=profile),
                         seated_table(summaries, profile=profile), *funnel_tables(summaries, profile),
                         paired_table(outcomes, profile) if outcomes else None)
             if t is not None and has_numbers(t)]
    ours = [without_empty_rows(t) for t in ours]
    paper = [paper_main_table(), paper_wiping_table("wipe-id"), paper_wiping_table("wipe-ood"), paper_ablation_table()]
    return ours, paper


def write_tables(tables, out_dir):
    """<name>.md, .csv and .tex of each table in out_dir (each written whole, then renamed into place)."""
    from phaforce_bench.lib.io import atomic_write_text

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for table in tables:
        for suffix, render in ((".md", to_markdown), (".csv", to_csv), (".tex", to_latex)):
            atomic_write_text(out_dir / f"{table.name}{suffix}", render(table) + ("" if suffix == ".csv" else "\n"))
