"""`phaforce-bench tables`: the paper's tables from evaluation records, and the paper's own numbers beside them."""

from pathlib import Path


def add_arguments(p):
    p.add_argument("results", nargs="*", help="eval *.summary.json files, or folders holding eval_*.summary.json")
    p.add_argument("--profile", help="the profile to tabulate where the records hold several")
    p.add_argument("--out", help="also write <table>.md / .csv / .tex into this folder")
    p.add_argument("--against", metavar="FOLDER",
                   help="instead, the table of what changed from the records in FOLDER (e.g. the study under the "
                        "previous protocol, results/archive/protocol_v2/cpu) to these: per method and task, the "
                        "success rate in each, the change and the rank (table 'change')")
    p.add_argument("--fill", nargs="+", metavar="MARKDOWN",
                   help="then put the current text of each table file named by a '<!-- table: FILE -->' ... "
                        "'<!-- /table -->' block into these Markdown files (e.g. README.md; paths relative to each "
                        "file); without results, only that")
    p.add_argument("--labels", nargs=2, default=("before", "after"), metavar=("BEFORE", "AFTER"),
                   help="--against: the two sets' column names (e.g. v2 v3)")


def main(args):
    if not args.results and not args.fill:
        raise ValueError("tables: give evaluation records (files or folders), or --fill MARKDOWN")
    if args.results:
        _tables(args)
    for path in args.fill or ():
        from phaforce_bench.reporting.readme import fill_file

        print(f"{path}: {'tables filled' if fill_file(path) else 'its tables already current'}")


def _tables(args):
    from phaforce_bench.reporting.tables import (all_tables, load_outcomes, load_summaries, summary_files,
                                                 to_markdown, write_tables)

    from phaforce_bench.lib.io import check_writable

    if args.out:  # a folder (made if missing), checked before any record is read
        check_writable(Path(args.out) / "main.md", "--out")
    files = summary_files(args.results)
    if args.against:
        from phaforce_bench.reporting.tables import change_table

        table = change_table(load_summaries(summary_files([args.against])), load_summaries(files),
                             tuple(args.labels), args.profile)
        if args.out:
            write_tables([table], args.out)
        print(f"{table.caption}\n\n{to_markdown(table)}")
        return
    ours, paper = all_tables(load_summaries(files), args.profile, load_outcomes(files))
    if args.out:
        write_tables(ours + paper, args.out)
    for heading, tables in (("This benchmark (simulation)", ours), ("The paper (real robot), for comparison", paper)):
        print(f"## {heading}\n")
        for table in tables:
            print(f"{table.caption}\n\n{to_markdown(table)}\n")
    if args.out:
        print(f"wrote {len(ours) + len(paper)} tables (.md, .csv, .tex) to {args.out}")
