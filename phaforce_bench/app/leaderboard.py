"""`phaforce-bench leaderboard`: results folders merged into one table, ranked by average success rate; one row per
method and profile (a profile's per-task recipe is the profile's), a recipe changed from it a row apart."""

from phaforce_bench.app.options import add_import_option, run_imports


def add_arguments(p):
    p.add_argument("results", nargs="+", help="results folders (of `run`, or holding eval_*.summary.json)")
    p.add_argument("--csv", help="also write the table as CSV here")
    add_import_option(p)


def profile_hash(method, profile, task):
    """The config hash of `method`'s training under `profile` for `task` (the profile's overrides for its
    demonstration task applied, TASK_PROFILES: app.train.resolved_config), or None where the method, profile or
    task is not known here: what a record of the profile's own recipe carries (reporting.leaderboard)."""
    from phaforce_bench.app.records import config_hash
    from phaforce_bench.app.train import resolved_config

    try:
        return config_hash(resolved_config(method, profile, task=task))
    except (ValueError, KeyError, TypeError):
        return None


def main(args):
    from phaforce_bench.lib.io import atomic_write_text
    from phaforce_bench.reporting.leaderboard import leaderboard
    from phaforce_bench.reporting.tables import to_csv, to_markdown

    run_imports(args)
    table = leaderboard(args.results, profile_hash=profile_hash)
    print(f"{table.caption}\n\n{to_markdown(table)}")
    if args.csv:
        atomic_write_text(args.csv, to_csv(table))
        print(f"\nwrote {args.csv}")
