"""`phaforce-bench diag NAME`: diagnostics that find where a policy's rollouts stop, and why.

Each diagnostic is a module of this package with `add_arguments(parser)` and `main(args)`, listed in DIAGNOSTICS
(name -> (module, one line of help)); only the module of the diagnostic given is imported.
"""

import importlib

DIAGNOSTICS = {}


def add_arguments(p):
    sub = p.add_subparsers(dest="diagnostic", required=True, metavar="NAME")
    for name, (module, text) in DIAGNOSTICS.items():
        q = sub.add_parser(name, help=text, description=text)
        q.set_defaults(diag_module=module)
        importlib.import_module(f"phaforce_bench.app.diag.{module}").add_arguments(q)


def main(args):
    importlib.import_module(f"phaforce_bench.app.diag.{args.diag_module}").main(args)
