"""`phaforce-bench diag eval-table SUMMARY...`: the Markdown table of `phaforce-bench eval` summaries, built from
their records (never from file names).

    phaforce-bench diag eval-table results/archive/protocol_v2/per_method/eval_*.summary.json   # or the folder

One row per (method, profile); one column per task that any summary evaluated, in the registry's order; then the
wiping figures and the failed trials by the furthest phase they reached (phaforce_bench.reporting.summary_table).
`phaforce-bench tables` makes the paper's tables instead: one profile, the five tasks, no failures by phase.
"""


def add_arguments(p):
    p.add_argument("summaries", nargs="+", metavar="SUMMARY",
                   help="eval *.summary.json files, or folders holding eval_*.summary.json")


def main(args):
    from phaforce_bench.reporting.summary_table import summary_markdown
    from phaforce_bench.reporting.tables import load_summaries, summary_files

    print(summary_markdown(load_summaries(summary_files(args.summaries))))
