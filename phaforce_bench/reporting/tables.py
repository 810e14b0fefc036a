"""The paper's tables built from evaluation records, in Markdown, CSV and LaTeX (booktabs).

    summaries = load_summaries(Path("results/cpu/eval").glob("eval_*.summary.json"))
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

This module is the one entry point: `all_tables` picks what a study's records fill, and every name of the pieces is
importable from here. Each piece has one job:

    records        loading: the summaries, the per-trial outcomes, the files a folder names
    rows           which methods a table lists, in which order, under which label; the success-rate cells
    study_tables   building the benchmark's tables from the records
    paper_tables   building the paper's own tables, laid out alike
    render         the Table, and its Markdown, CSV and LaTeX; write_tables
"""

from phaforce_bench.reporting.paper_tables import paper_ablation_table, paper_main_table, paper_wiping_table
from phaforce_bench.reporting.records import cells_by_method, load_outcomes, load_summaries, summary_files
from phaforce_bench.reporting.render import Table, to_csv, to_latex, to_markdown, write_tables
from phaforce_bench.reporting.rows import (MISSING, RATE_KEYS, SEEDS_NOTE, TASK_LABELS, TASKS, all_rows, has_seeds,
                                           method_label, method_tables, rate_cells, row_label, sr_cell, table_rows,
                                           wiping_cells)
from phaforce_bench.reporting.study_tables import (ablation_table, change_table, failure_mode_table, funnel_tables,
                                                   main_table, paired_counts, paired_table, rank_agreement_table,
                                                   seated_table, sweep_table, wiping_table)
from phaforce_bench.reporting.summary import RecordError

__all__ = [
    "MISSING", "RATE_KEYS", "SEEDS_NOTE", "TASK_LABELS", "TASKS", "RecordError", "Table", "ablation_table",
    "all_rows", "all_tables", "cells_by_method", "change_table", "failure_mode_table", "funnel_tables", "has_numbers",
    "has_seeds", "load_outcomes", "load_summaries", "main_table", "method_label", "method_tables", "paired_counts",
    "paired_table", "paper_ablation_table", "paper_main_table", "paper_wiping_table", "rank_agreement_table",
    "rate_cells", "row_label", "seated_table", "sr_cell", "summary_files", "sweep_table", "table_rows", "to_csv",
    "to_latex", "to_markdown", "wiping_cells", "wiping_table", "without_empty_rows", "write_tables",
]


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
    variants = main_table(summaries, profile, methods=table_rows(cells_by_method(summaries, profile), "ablation"),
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
