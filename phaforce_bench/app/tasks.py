"""`phaforce-bench tasks [NAME ...]`: the task declarations, their phases and corrective subspaces."""


def add_arguments(p):
    p.add_argument("names", nargs="*", help="only these tasks (default: every registered one)")


def main(args):
    from phaforce_bench.core.registry import format_task_table

    print(format_task_table(args.names or None))
