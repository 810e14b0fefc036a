"""The command line shared by the mechanism scripts (phaforce_mechanisms.py, rdp_mechanisms.py):

    python benchmarks/<script>.py RUN DATA [--out JSON]     measure a run on its held-out demonstrations
    python benchmarks/<script>.py --table JSON ...          the Markdown table of earlier measurements
"""

import argparse
import json
import sys

from phaforce_bench.lib.io import atomic_write_json


def main(measure, table, script, description, argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--table"]:
        print(table(argv[1:]))
        return
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("run")
    parser.add_argument("data")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    out = measure(args.run, args.data)
    out["command"] = "python " + " ".join([f"benchmarks/{script}"] + argv)
    print(json.dumps(out, indent=1))
    if args.out:
        atomic_write_json(args.out, out)
