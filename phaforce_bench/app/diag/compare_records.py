"""`phaforce-bench diag compare-records A B`: do two sets of evaluation records agree trial by trial? The
reproducibility check of a rerun: the same command on the same machine must give the same outcome and metrics for
every seed.

    phaforce-bench diag compare-records results/archive/protocol_v2/cpu/eval results/archive/protocol_v2/per_method
    # eval_<method>_<task>.jsonl in both: protocol v2's study against its per-method evaluations

For every eval_<method>_<task>.jsonl present in both folders: the seeds in common, how many trials agree exactly
(success and every metric both records have; a metric added to the task since one of them was written is named, not
compared), and the first seed that differs (phaforce_bench.reporting.records_compare). Exit status 1 if any pair
differs.
"""


def add_arguments(p):
    p.add_argument("a", metavar="A", help="a results folder holding eval_<method>_<task>.jsonl")
    p.add_argument("b", metavar="B", help="the folder to hold it against")


def main(args):
    from phaforce_bench.reporting.records_compare import compare_records

    text, differs = compare_records(args.a, args.b)
    print(text)
    if differs:
        raise SystemExit(1)
