"""A table and its renderings: Markdown, CSV and LaTeX (booktabs), and the three files of each in a folder.

A `Table` holds its rows twice: as printed (Markdown and LaTeX cells) and as numbers (the CSV's values), so a
renderer only lays out what a builder (study_tables, paper_tables) put in.
"""

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path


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


def write_tables(tables, out_dir):
    """<name>.md, .csv and .tex of each table in out_dir (each written whole, then renamed into place)."""
    from phaforce_bench.lib.io import atomic_write_text

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for table in tables:
        for suffix, render in ((".md", to_markdown), (".csv", to_csv), (".tex", to_latex)):
            atomic_write_text(out_dir / f"{table.name}{suffix}", render(table) + ("" if suffix == ".csv" else "\n"))
