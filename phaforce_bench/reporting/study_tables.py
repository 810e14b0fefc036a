"""The benchmark's own tables, each built from evaluation records (records.load_summaries, load_outcomes): the
paper's main, wiping and ablation tables laid out as the paper's, and what the paper has no table for (what changed
between two sets of records, the rank agreement with the paper, the failure modes, the plug-in trials seated, each
task's funnel, the paired comparisons, a sweep's curve).
"""

import math

from phaforce_bench.lib.stats import kendall_tau_b, mcnemar_exact
from phaforce_bench.reporting import paper_results
from phaforce_bench.reporting.records import cells_by_method
from phaforce_bench.reporting.render import Table
from phaforce_bench.reporting.rows import (MISSING, RATE_KEYS, SEEDS_NOTE, TASK_LABELS, TASKS, all_rows, has_seeds,
                                           method_label, rate_cells, row_label, sr_cell, table_rows, wiping_cells)
from phaforce_bench.reporting.summary import RecordError, seed_order


def main_table(summaries, profile=None, methods=None, name="main", what="Success rate (%) per task"):
    """The paper's Table "main": success rate (%) per task and the average (over the five tasks, "-" if one is
    missing), with the Wilson interval in brackets; one row per evaluated method that declares "main" in its
    Policy.tables. With the ablation rows as `methods` and another name: the same layout for PhaForce's variants
    on every task they were evaluated on (table "variants")."""
    by_method = cells_by_method(summaries, profile)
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
        row, latex, rates = rate_cells(method, by_method.get(method, {}), TASKS, values, seeded)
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
    b, a = cells_by_method(before, profile), cells_by_method(after, profile)
    methods = all_rows(set(a) & set(b))
    seeded = has_seeds({m: a[m] for m in methods}, TASKS) or has_seeds({m: b[m] for m in methods}, TASKS)
    table = Table("change", f"Success rate (%) per method and task, {labels[0]} against {labels[1]} (the methods and "
                            f"tasks both evaluate); rank: among those methods on that task (1 = best)"
                            f"{SEEDS_NOTE if seeded else ''}.",
                  ["Method", "Task", labels[0], labels[1], "change (points)", f"rank {labels[0]} -> {labels[1]}"],
                  csv_columns=["method", "task", "sr_before", "seeds_before", "sr_after", "seeds_after", "change",
                               "rank_before", "rank_after"])
    for task in TASKS:
        cells = {m: (sr_cell(b[m][task]), sr_cell(a[m][task])) for m in methods if task in a[m] and task in b[m]}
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


def wiping_table(summaries, task, profile=None, methods=None):
    """The paper's wiping table for `task` (wipe-id / wipe-ood): SR, wiping score, mean F_n, over- and
    under-pressure ratios (score and under-pressure "-" where SR = 0, as the paper prints them)."""
    by_method = cells_by_method(summaries, profile)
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
        cell, tex, values = sr_cell(results)
        m = results["metrics"]
        over, under = 100 * m["over_pressure_ratio"], 100 * m["under_pressure_ratio"]
        force_c, over_c, under_c, score_c = wiping_cells(values["sr"], m["wiping_score"], m["mean_normal_force"],
                                                          over, under)
        label = row_label(method, {task: results}, (task,), seeded)
        table.add([label, cell, score_c, force_c, over_c, under_c],
                  {"method": method, **values, "wiping_score": m["wiping_score"],
                   "mean_normal_force": m["mean_normal_force"], "over_pressure_pct": over, "under_pressure_pct": under},
                  [label, tex, score_c, force_c, over_c, under_c])
    return table


def ablation_table(summaries, profile=None):
    """The paper's Table "ablation": USB SR, Wipe-OOD SR and the Wipe-OOD wiping score of the variants."""
    by_method = cells_by_method(summaries, profile)
    table = Table("ablation", "Ablations: success rate (%) on USB and Wipe-OOD, and the Wipe-OOD wiping score.",
                  ["Method", "USB SR", "Wipe-OOD SR", "Wiping score"],
                  csv_columns=["method"] + [f"{t}_{k}" for t in ("usb", "wipe-ood") for k in RATE_KEYS]
                  + ["wipe-ood_wiping_score"])
    seeded = has_seeds({m: by_method.get(m, {}) for m in table_rows(by_method, "ablation")}, ("usb", "wipe-ood"))
    for method in table_rows(by_method, "ablation"):
        by_task, values = by_method.get(method, {}), {"method": method}
        row, latex, _ = rate_cells(method, by_task, ("usb", "wipe-ood"), values, seeded)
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
    by_method = cells_by_method(summaries, profile)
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
    by_method = cells_by_method(summaries, profile)
    methods = [m for m in table_rows(by_method, "main") if m in paper_results.MAIN]
    ours = {m: {t: sr_cell(r)[2]["sr"] for t, r in by_method[m].items() if t in TASKS} for m in methods}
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
    by_method = cells_by_method(summaries, profile)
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
    by_method = cells_by_method(summaries, profile)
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
    by_method = cells_by_method(outcomes, profile)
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
            cell, _, rate = sr_cell(results)
            force = results["metrics"].get("mean_normal_force")
            row.append(cell + (f" ({force:.1f} N)" if force is not None and force == force else ""))
            values_row.update({f"sr@{v:g}": rate["sr"], f"sr_lo@{v:g}": rate["sr_lo"], f"sr_hi@{v:g}": rate["sr_hi"],
                               f"mean_normal_force@{v:g}": force})
        table.add(row, values_row)
    return table
