"""Do two sets of evaluation records agree trial by trial? The reproducibility check of a rerun: the same command
on the same machine must give the same outcome and metrics for every seed.

    python benchmarks/compare_records.py results/cpu/eval results      # eval_<method>_<task>.jsonl in both

For every eval_<method>_<task>.jsonl present in both folders: the seeds in common, how many trials agree exactly
(success and every metric both records have; a metric added to the task since one of them was written, e.g.
the plug-in tasks' success_once, is named, not compared), and the first seed that differs. Exit status 1 if any
pair differs.
"""

import json
import sys
from pathlib import Path


def trials(path):
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {r["seed"]: (r["success"], r["metrics"]) for r in rows if "seed" in r}


def _same(x, y):
    return x == y or (x != x and y != y)


def compare(a_dir, b_dir):
    lines = ["| records | seeds in common | identical trials | first seed that differs | metrics in one only |",
             "|---|---|---|---|---|"]
    differs = 0
    for a in sorted(Path(a_dir).glob("eval_*.jsonl")):
        b = Path(b_dir) / a.name
        if not b.exists():
            continue
        ta, tb = trials(a), trials(b)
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


if __name__ == "__main__":
    text, differs = compare(*sys.argv[1:3])
    print(text)
    sys.exit(1 if differs else 0)
