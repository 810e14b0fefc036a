"""The rows of the tables and their success-rate cells: which methods a table lists, in which order and under
which label (each method's Policy class declares label, table_order and tables; found through the registry, so an
outside method is a row like the project's), and how a results dict prints (one training run's rate with its 95 %
Wilson interval, several seeds' mean with their range).
"""

from phaforce_bench.lib.stats import wilson_interval
from phaforce_bench.reporting import paper_results
from phaforce_bench.reporting.summary import seed_rates

TASKS = paper_results.TASK_COLUMNS
TASK_LABELS = {"charger": "Charger", "usb": "USB", "drawer": "Drawer", "wipe-id": "Wipe-ID", "wipe-ood": "Wipe-OOD"}
MISSING = "-"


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


def sr_cell(results):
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


def rate_cells(method, by_task, tasks, values, seeded=False):
    """The method's label (with its seed count if `seeded`) and its success-rate cell on each of `tasks` ("-" where
    not evaluated), in Markdown and LaTeX; fills values[f"{task}_{key}"]. Returns (markdown cells, LaTeX cells, the
    rates present)."""
    label = row_label(method, by_task, tasks, seeded)
    row, latex, rates = [label], [label], []
    for t in tasks:
        cell = tex = MISSING
        if t in by_task:
            cell, tex, v = sr_cell(by_task[t])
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


def wiping_cells(sr, score, force, over, under):
    """The paper prints score and under-pressure as "--" where no trial succeeded."""
    def num(x, fmt):
        return MISSING if x is None else fmt.format(x)
    def pct(x):  # 0.22 % stays 0.22 %, 21.5 % prints 21.5 %
        return MISSING if x is None else f"{x:.2f}%" if x < 1 else f"{x:.1f}%"
    failed = sr == 0
    return [num(force, "{:.1f}"), pct(over), MISSING if failed else pct(under), MISSING if failed else num(score, "{:.2f}")]
