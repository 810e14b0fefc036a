"""`phaforce-bench diag NAME`: diagnostics that find where a policy's rollouts stop, and why.

Each diagnostic is a module of this package with `add_arguments(parser)` and `main(args)`, listed in DIAGNOSTICS
(name -> (module, one line of help)); only the module of the diagnostic given is imported.
"""

DIAGNOSTICS = {
    "mechanisms": ("mechanisms", "a PhaForce or RDP run's modules on its held-out demos: CAP anticipation, Fast vs "
                                 "teacher; RDP tokenizer reconstruction, wrench swap"),
    "compare-records": ("compare_records", "do two folders of evaluation records agree trial by trial (the "
                                           "reproducibility check; exit 1 if not)"),
    "paired": ("paired", "two methods on the same seeds: trials only one solved, McNemar's exact p, per task"),
    "eval-table": ("eval_table", "Markdown table of eval summaries of any profiles and tasks, with failures by phase"),
    "trace-wipe": ("trace_wipe", "where on the board a wiping policy is when the wipe is (or should be) over"),
    "trace-fast": ("trace_fast", "does the Fast corrector absorb a raised board: F_n, belief, p_c and xi_z while "
                                 "pressing"),
    "cap-cues": ("cap_cues", "what CAP reads to say 'in contact': p_c on frames without force or at the demo height"),
    "trace-seated": ("trace_seated", "how hard a policy presses a plug it has seated, and whether it stays seated"),
    "trace-gripper": ("trace_gripper", "where a policy first commands a close, against its demonstrations' closes"),
    "openloop-gripper": ("openloop_gripper", "the widths a policy's chunks command on its demonstrations' own frames"),
    "sweep-failures": ("sweep_failures", "where a sweep's cells without a success stop: phase reached, pressing, "
                                         "reruns' end state"),
    "rdp-held-wrench": ("rdp_held_wrench", "RDP without its reactive path: each chunk decoded once with the wrench "
                                           "held, evaluated"),
    "horizons": ("horizons", "each task's expert episode lengths over the demonstration seeds against its horizon "
                             "and the headroom rule (>= 2x median, >= 1.3x longest)"),
    "teacher-gains": ("teacher_gains", "the demonstrations replayed with the task's teachers as Fast at scaled gains: "
                                       "how strong a correction this simulation's contact wants"),
    "diverge": ("diverge", "one seed in two settings (--against KEY=VALUE): the first step where the rollouts "
                           "differ, and the contacts there that set them apart"),
    "pb-isolation": ("pb_isolation", "PhaForce's phase belief in the Slow gates vs the Fast route, composed from "
                                     "PhaForce and w/o PB"),
}


def add_arguments(p, argv=None):
    """argv: the words after `diag`; only the diagnostic they name is imported (None: every one, for --help tests).
    Each diagnostic's `main` becomes args.func, which the CLI calls."""
    from phaforce_bench.app.cli import lazy_subcommands

    lazy_subcommands(p, DIAGNOSTICS, "phaforce_bench.app.diag", "diagnostic", argv, metavar="NAME")


def main(args):  # the verb's main by the CLI's contract; the diagnostic's own main, set by its subparser, overrides it
    args.func(args)
