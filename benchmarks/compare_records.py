"""Do two sets of evaluation records agree trial by trial? The reproducibility check of a rerun: the same command
on the same machine must give the same outcome and metrics for every seed.

    python benchmarks/compare_records.py results/cpu/eval results      # eval_<method>_<task>.jsonl in both

For every eval_<method>_<task>.jsonl present in both folders: the seeds in common, how many trials agree exactly
(success and every metric), and the first seed that differs. Exit status 1 if any pair differs.
"""

import json
import sys
from pathlib import Path


def trials(path):
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {r["seed"]: (r["success"], r["metrics"]) for r in rows if "seed" in r}


def compare(a_dir, b_dir):
    lines, differs = ["| records | seeds in common | identical trials | first seed that differs |", "|---|---|---|---|"], 0
    for a in sorted(Path(a_dir).glob("eval_*.jsonl")):
        b = Path(b_dir) / a.name
        if not b.exists():
            continue
        ta, tb = trials(a), trials(b)
        common = sorted(set(ta) & set(tb))
        same = [s for s in common if ta[s] == tb[s]]
        first = next((s for s in common if ta[s] != tb[s]), None)
        differs += first is not None
        name = a.name.removeprefix("eval_").removesuffix(".jsonl")
        lines.append(f"| {name} | {len(common)} | {len(same)} | {'-' if first is None else first} |")
    return "\n".join(lines), differs


if __name__ == "__main__":
    text, differs = compare(*sys.argv[1:3])
    print(text)
    sys.exit(1 if differs else 0)
