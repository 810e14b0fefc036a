"""The README's results section from a `phaforce-bench run` results folder: what ran (command, date, code version,
machine, wall time over its sessions), the simulation's tables as the runner wrote them (<out>/summary.md, up
to the paper's), and the run's plots.

    python benchmarks/readme_results.py results/cpu      # Markdown on stdout; refresh_tables.sh puts it in the README
"""

import json
import sys
from pathlib import Path

PAPER_HEADING = "## The paper (real robot), for comparison"


def readme_results(out):
    out = Path(out)
    run = json.loads((out / "run.json").read_text())
    summary = (out / "summary.md").read_text()
    ours, _, rest = summary.partition(PAPER_HEADING)
    ours = ours.split("## This benchmark (simulation)\n", 1)[-1].strip()
    sweeps = ["##" + part for part in rest.split("\n##")[1:] if part.startswith(" Sweep:")]  # after the paper's
    ours = "\n\n".join([ours] + [part.strip().replace("## Sweep:", "Sweep:", 1) for part in sweeps])
    dates = sorted({s["date"] for s in run["sessions"]})
    hours = run["total_wall_s"] / 3600
    lines = [f"`{run['command']}` ({', '.join(dates)}; {len(run['sessions'])} session(s), {hours:.1f} h of wall time "
             f"in all; code {run['code_version']}; {run['machine']}). Per-trial records in `{out}/eval/`, every "
             f"table in Markdown, CSV and LaTeX in `{out}/tables/` (the paper's own beside them as `paper_*`).",
             "", ours, ""]
    for plot in sorted((out / "plots").glob("*.png")):
        lines.append(f"![{plot.stem.replace('_', ' ')}]({plot.as_posix()})")
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    print(readme_results(sys.argv[1]), end="")
