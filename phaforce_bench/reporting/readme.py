"""Generated tables inside hand-written Markdown (the README's Results): each is a copy of a table file that
`phaforce-bench run` or `phaforce-bench tables --out` wrote, between two markers that name the file:

    <!-- table: results/cpu/tables/main.md -->
    | Method | Charger | ... |
    <!-- /table -->

`fill_tables` puts each named file's current text between its markers (paths relative to the Markdown file's folder),
so a regenerated study reaches the README by one command (`phaforce-bench tables --fill README.md`) instead of by
hand, and a test can check that the committed README shows the committed tables."""

import re
from pathlib import Path

OPEN = re.compile(r"^<!-- table: (\S+) -->$")
CLOSE = "<!-- /table -->"


def fill_tables(text, root, source="the Markdown"):
    """`text` with every marked block replaced by its file's text (stripped, relative to `root`). ValueError naming
    `source` and the line of a marker left open, a close without an open or a nested open; FileNotFoundError naming
    the marker's file when it is missing."""
    out, lines, i = [], text.split("\n"), 0
    while i < len(lines):
        line = lines[i]
        if line == CLOSE:
            raise ValueError(f"{source}, line {i + 1}: {CLOSE} without a '<!-- table: FILE -->' before it")
        m = OPEN.match(line)
        out.append(line)
        i += 1
        if not m:
            continue
        start = i
        while i < len(lines) and lines[i] != CLOSE:
            if OPEN.match(lines[i]):
                raise ValueError(f"{source}, line {i + 1}: a table marker inside the one opened at line {start}")
            i += 1
        if i == len(lines):
            raise ValueError(f"{source}, line {start}: {line} is never closed by {CLOSE}")
        path = Path(root) / m[1]
        if not path.is_file():
            raise FileNotFoundError(f"{source}, line {start}: {m[1]}: no such table file (under {root})")
        out += [path.read_text().strip(), CLOSE]
        i += 1
    return "\n".join(out)


def fill_file(path):
    """Fill the marked tables of the Markdown file `path` in place (write-then-rename); True if its text changed."""
    from phaforce_bench.lib.io import atomic_write_text

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"--fill {path}: no such file")
    text = path.read_text()
    filled = fill_tables(text, path.parent, str(path))
    if filled != text:
        atomic_write_text(path, filled)
    return filled != text
