"""`phaforce-bench leaderboard`: results folders merged into one table, ranked by average success rate."""

from phaforce_bench.app.options import add_import_option, run_imports


def add_arguments(p):
    p.add_argument("results", nargs="+", help="results folders (of `run`, or holding eval_*.summary.json)")
    p.add_argument("--csv", help="also write the table as CSV here")
    add_import_option(p)


def main(args):
    from phaforce_bench.lib.io import atomic_write_text
    from phaforce_bench.reporting.leaderboard import leaderboard
    from phaforce_bench.reporting.tables import to_csv, to_markdown

    run_imports(args)
    table = leaderboard(args.results)
    print(f"{table.caption}\n\n{to_markdown(table)}")
    if args.csv:
        atomic_write_text(args.csv, to_csv(table))
        print(f"\nwrote {args.csv}")
