"""The `phaforce-bench` command line.

One module of phaforce_bench.app per verb, each with `add_arguments(parser)` and `main(args)`:

    phaforce-bench run       --profile quick|cpu|paper [--out results/<profile>]    the study, resumable
    phaforce-bench tables    results/cpu/eval [--out DIR]       the paper's tables from evaluation records
    phaforce-bench leaderboard results/cpu results/quick        results folders ranked in one table
    phaforce-bench tasks | methods                              what the registry finds
    phaforce-bench collect   --task usb --episodes 80 --out data/usb.hdf5
    phaforce-bench train     --method dp --task usb --data data/usb.hdf5 --profile cpu --out runs/dp_usb
    phaforce-bench eval      --checkpoint runs/dp_usb/policy.pt --task usb --trials 20 --seed 1000
    phaforce-bench diag NAME --checkpoint ... --task ... --seeds ...   where a policy's rollouts stop, and why
    phaforce-bench plot | validity | perf | snapshot

Tasks and methods are found by name through the registry (entry points, phaforce_bench/core/registry.py).
Bad values exit with status 2 and a message naming the option.
"""

import argparse
import importlib
import inspect
import sys

# verb -> (module of phaforce_bench.app, one line of help), in the order `--help` lists them. Only the module of the
# verb given is imported (`phaforce-bench --help` and `tasks` start without loading torch).
VERBS = {
    "tasks": ("tasks", "print the task declarations: phases and corrective subspaces"),
    "methods": ("methods", "list the registered methods"),
    "run": ("run", "the study in one command: collect -> train -> evaluate -> the paper's tables (resumable: rerun "
                   "the same command to continue)"),
    "tables": ("tables", "the paper's tables from evaluation records (Markdown, CSV, LaTeX), and the paper's own "
                         "numbers beside them"),
    "leaderboard": ("leaderboard", "results folders merged into one table ranked by average success rate"),
    "collect": ("collect", "scripted-expert demonstrations of a task, labelled, into one HDF5 file"),
    "train": ("train", "train a method on a collected dataset"),
    "eval": ("evaluate", "evaluate a checkpoint through the slow-fast executor"),
    "diag": ("diag", "diagnostics: where a policy's rollouts stop and why (phaforce-bench diag --help lists them)"),
    "plot": ("plot", "one episode's contact probability, phase belief and F_z (the paper's force figure)"),
    "validity": ("validity", "benchmark validity: expert success, force being necessary (docs/tasks/)"),
    "perf": ("perf", "measure simulation, rendering, planning (--plan) or training (--train) speed"),
    "snapshot": ("snapshot", "save one image from each camera"),
}


def lazy_subcommands(parser, table, package, dest, argv=None, **kw):
    """Subcommands of `parser` from `table` (name -> (module of `package`, one line of help)); each module has
    `add_arguments(parser[, argv])` and `main(args)`, which becomes the subcommand's `func`.

    argv: the words after this command; only the module of the subcommand they name is imported, and handed the
    words after its name if it takes `argv` (a subcommand with subcommands of its own, as diag). None: every one
    (help and tests)."""
    chosen = next((a for a in argv if not a.startswith("-")), None) if argv is not None else None
    sub = parser.add_subparsers(dest=dest, required=True, **kw)
    for name, (module_name, text) in table.items():
        p = sub.add_parser(name, help=text, description=text)
        if argv is None or name == chosen:
            module = importlib.import_module(f"{package}.{module_name}")
            if "argv" in inspect.signature(module.add_arguments).parameters:
                module.add_arguments(p, argv=None if argv is None else argv[argv.index(name) + 1:])
            else:
                module.add_arguments(p)
            p.set_defaults(func=module.main)
    return sub


def build_parser(argv=None):
    """The parser; argv: the command line, whose verb alone is imported (None: every verb, for help tests)."""
    parser = argparse.ArgumentParser(prog="phaforce-bench", description=__doc__.split("\n")[0])
    lazy_subcommands(parser, VERBS, "phaforce_bench.app", "command", argv)
    return parser


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv).parse_args(argv)
    from phaforce_bench.app.runner.scheduler import watch_runner

    watch_runner()  # a job of `phaforce-bench run`: end with the runner, even one killed with SIGKILL
    try:
        args.func(args)
    except (ValueError, FileNotFoundError, ModuleNotFoundError) as e:
        # Bad input: say what was wrong, without a traceback from deep inside a library.
        print(f"phaforce-bench {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # the system refused (disk full, permissions): say which file and why
        print(f"phaforce-bench {args.command}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C: one line, not a traceback; 130 as a shell reports SIGINT
        print(f"phaforce-bench {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
