"""`phaforce-bench diag paired A B`: two methods evaluated on the same seeds, per task: the trials only one of them
solved and McNemar's exact test (two-sided binomial on the discordant pairs; phaforce_bench.lib.stats.mcnemar_exact).
`phaforce-bench tables` prints the same comparison for PhaForce against each method (tables.paired_table); this
compares any two, diagnostics included.

    phaforce-bench diag paired phaforce dp [--tasks charger usb drawer wipe-id wipe-ood] [--results DIR]
    phaforce-bench diag paired archive/protocol_v2/per_method/phaforce diagnostics/slow_learned_fast_uniform \
        --results results

A method is read from <results>/eval_<method>_<task>.jsonl (default results: the per-method records of protocol v2,
results/archive/protocol_v2/per_method); "folder/name" reads <results>/folder/eval_<name>_<task>.jsonl (e.g.
diagnostics/slow_learned_fast_uniform, written by phaforce-bench diag pb-isolation). Nothing is printed where no
task has both methods' records.
"""

from phaforce_bench.reporting.records_compare import DEFAULT_TASKS


def add_arguments(p):
    p.add_argument("a", metavar="A", help="a method (or folder/name of a diagnostic's records)")
    p.add_argument("b", metavar="B", help="the method to compare it with")
    p.add_argument("--tasks", nargs="*", default=list(DEFAULT_TASKS), help="the tasks to compare on")
    p.add_argument("--results", default="results/archive/protocol_v2/per_method",
                   help="the folder of the eval records (default: results/archive/protocol_v2/per_method)")


def main(args):
    from phaforce_bench.reporting.records_compare import paired_markdown

    text = paired_markdown(args.results, args.a, args.b, args.tasks)
    if text:
        print(text)
