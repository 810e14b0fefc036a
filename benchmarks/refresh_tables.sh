#!/usr/bin/env bash
# (Re)fill the generated blocks (between <!-- NAME --> markers) of BENCHMARKS.md and README.md from the current records
cd "$(dirname "$0")/.."
phaforce-bench diag eval-table results/eval_*.summary.json > /tmp/results_table.md 2>/dev/null
phaforce-bench diag mechanisms --table results/phaforce/mechanisms_*.json > /tmp/mech_table.md
phaforce-bench diag mechanisms --table results/rdp/mechanisms_*.json > /tmp/rdp_mech_table.md
phaforce-bench diag pb-isolation --table usb wipe-id wipe-ood > /tmp/pb_table.md 2>/dev/null
python -c "
from pathlib import Path
from phaforce_bench.reporting.tables import failure_mode_table, load_summaries, to_markdown
print(to_markdown(failure_mode_table(load_summaries(Path('results').glob('eval_*.summary.json')))))" > /tmp/modes.md 2>/dev/null
{ phaforce-bench diag paired phaforce dp; for m in phaforce_wo_fast phaforce_wo_pb phaforce_wo_ori rdp; do
    phaforce-bench diag paired phaforce "$m" | sed '1s/^|/\n|/'; done; } > /tmp/paired.md
# The README's CPU_RUN_RESULTS block is the protocol-v2 study until the v3 re-run in results/cpu/ is whole.
CPU_STUDY=results/protocol_v2/cpu
[ -f $CPU_STUDY/summary.md ] && python benchmarks/readme_results.py $CPU_STUDY > /tmp/cpu_run.md
python - <<'PY'
import os
import re
full = open("/tmp/results_table.md").read().rstrip()
table = full.split("\n\n")[0].rstrip()
wiping = [l for l in full.splitlines() if l.startswith("- ") and "wiping score" in l]
readme_table = (table + "\n\nWiping figures (mean over trials; F_n is the sponge-board normal force in the wiping phase):\n\n"
                + "\n".join(wiping))
blocks = {"RESULTS_TABLE": full, "MECHANISMS_TABLE": open("/tmp/mech_table.md").read().rstrip(),
          "PAIRED_TABLES": open("/tmp/paired.md").read().rstrip(), "README_TABLE": readme_table,
          "PB_ISOLATION_TABLE": open("/tmp/pb_table.md").read().rstrip(),
          "FAILURE_MODES_TABLE": open("/tmp/modes.md").read().rstrip(),
          "RDP_MECHANISMS_TABLE": open("/tmp/rdp_mech_table.md").read().rstrip()}
if os.path.exists("/tmp/cpu_run.md"):  # the committed `run --profile cpu`, once it has written its tables
    blocks["CPU_RUN_RESULTS"] = open("/tmp/cpu_run.md").read().rstrip()
for p in ("BENCHMARKS.md", "README.md"):
    s = open(p).read()
    for key, text in blocks.items():
        s = re.sub(rf"<!-- {key} -->\n.*?<!-- /{key} -->\n", lambda m: f"<!-- {key} -->\n{text}\n<!-- /{key} -->\n", s, flags=re.S)
    open(p, "w").write(s)
PY
