"""`phaforce-bench plot`: one episode's contact probability, phase belief and F_z (the paper's force figure)."""

from phaforce_bench.app.options import SEED, add_import_option, run_imports


def add_arguments(p):
    p.add_argument("--checkpoint", required=True, help="a policy with a phase predictor (phaforce and its variants)")
    p.add_argument("--task", required=True)
    p.add_argument("--seed", type=SEED, default=0, help="the episode's seed")
    p.add_argument("--out", required=True, help="figure file (.png or .pdf)")
    add_import_option(p)


def main(args):
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task
    from phaforce_bench.lib.io import check_writable
    from phaforce_bench.reporting.plots import episode_traces, plot_episode

    run_imports(args)
    check_writable(args.out, "--out")
    spec = get_task(args.task)
    policy, _ = load_policy(args.checkpoint, task=spec)
    traces = episode_traces(policy, spec, args.seed)
    plot_episode(traces, spec, args.out, title=f"{policy.name} on {spec.name}, seed {args.seed}:")
    print(f"wrote {args.out}")
