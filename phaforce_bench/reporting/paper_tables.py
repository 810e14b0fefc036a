"""The paper's own numbers (phaforce_bench.reporting.paper_results) as tables laid out like the benchmark's, each
captioned as the paper's: they stand beside the simulation's tables, never mixed into them.
"""

from phaforce_bench.reporting import paper_results
from phaforce_bench.reporting.render import Table
from phaforce_bench.reporting.rows import MISSING, TASK_LABELS, TASKS, method_label, wiping_cells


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
        force_c, over_c, under_c, score_c = wiping_cells(sr, score, force, over, under)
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
