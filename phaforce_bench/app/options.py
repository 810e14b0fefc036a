"""What the verbs share: argument types that exit with status 2 naming the option, the --import option, and the
header (date, command, machine) that perf, validity and eval write beside their figures."""

import argparse
import datetime
import importlib
import json
import os
import shlex
import sys


def int_at_least(lo, hi=None):
    """argparse type: an integer >= lo (and <= hi if given); argparse then exits 2 naming the option."""

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"{value} is below the minimum {lo}")
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f"{value} is above the maximum {hi}")
        return value

    parse.__name__ = f"integer >= {lo}" if hi is None else f"integer in [{lo}, {hi}]"
    return parse


# Seeds go to np.random.seed (training), np.random.default_rng and env.reset(seed=): 0 .. 2**32 - 1 is what
# all of them accept (np.random.seed refuses more).
MAX_SEED = 2**32 - 1
COUNT, NON_NEGATIVE, SEED = int_at_least(1), int_at_least(0), int_at_least(0, MAX_SEED)


def check_seed_range(seed, count, option="--seed"):
    """Episodes seed, seed + 1, ..., seed + count - 1 must all be seeds: a ValueError naming `option` otherwise."""
    last = seed + count - 1
    if last > MAX_SEED:
        raise ValueError(f"{option} {seed}: the run uses seeds up to {last} ({count} episodes), above the maximum "
                         f"{MAX_SEED}; choose {option} <= {MAX_SEED - count + 1}")


def warn_above_cores(verb, workers, cost):
    """A warning on stderr when --workers exceeds this machine's cores (the processes share them: `cost`)."""
    cores = os.cpu_count()
    if cores and workers > cores:
        print(f"phaforce-bench {verb}: warning: --workers {workers} is more than this machine's {cores} cores; the "
              f"workers share them, so {cost}", file=sys.stderr)


def config_override(text):
    """argparse type: "key=value" -> (key, value), the value parsed as JSON where it is JSON."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=VALUE")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def add_import_option(p):
    p.add_argument("--import", dest="imports", action="append", default=[], metavar="MODULE",
                   help="import MODULE first: a convenience for tasks or methods registered by unpackaged "
                        "code (packaged ones are found by their entry points)")


def run_imports(args):
    """The --import modules, imported before the command resolves a task or method name."""
    if args.imports:
        sys.path.insert(0, os.getcwd())  # like `python -m`: modules of the current checkout
    for module in args.imports:
        importlib.import_module(module)


def command_line():
    return "phaforce-bench " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def command_record(results):
    """{date, command, machine, results}: what a figure written to results/ or BENCHMARKS.md carries."""
    from phaforce_bench.lib.machine import machine_description

    return {"date": datetime.date.today().isoformat(), "command": command_line(),
            "machine": machine_description(), "results": results}


def print_record(record, table, out=None):
    """The record's header and table on stdout, and the record as JSON in `out` if given."""
    from phaforce_bench.lib.io import atomic_write_json

    print(f"{record['date']} | {record['machine']}\n`{record['command']}`\n")
    print(table)
    if out:
        atomic_write_json(out, record)
        print(f"\nwrote {out}")
