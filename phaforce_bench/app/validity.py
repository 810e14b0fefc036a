"""Benchmark validity figures: the expert solves every task, and force is necessary.

`phaforce-bench validity --episodes 20 --seed 1000` runs, for every task (on seeds the tests do not
use), its scripted expert (success rate, 95 % Wilson interval, labeller/expert agreement, metric
means) and then the validity checks the task declares (`TaskSpec.validity_checks`: e.g. a blind
plug-in expert, a stiff drawer pull, the wipe-ood replays of the ID demonstrations). The checks live
with their tasks and are imported by reference; nothing here names a task. Figures go to the task pages
(docs/tasks/) with the command, date and machine.
"""

from phaforce_bench.core.figures import expert_figures, rate_figures
from phaforce_bench.lib.refs import resolve
from phaforce_bench.core.registry import get_task, task_names

DEFAULT_SEEDS = tuple(range(1000, 1020))  # `--episodes 20 --seed 1000`: seeds the tests do not use


def with_rate(figure, trials):
    """A check's figure with the success bookkeeping (counts, Wilson interval, text) added from its
    success_rate over `trials` episodes, where the check has not given it."""
    if "successes" not in figure:
        figure.update(rate_figures(round(figure["success_rate"] * trials), trials))
    return figure


def run_validity(tasks=None, seeds=DEFAULT_SEEDS, log=print):
    """{task: {figure label: figure}} for `tasks` (default: every registered task): "expert", then the
    figures of each declared ValidityCheck, in declaration order."""
    seeds = list(seeds)
    if not seeds:
        raise ValueError("run_validity needs at least one seed")
    results = {}
    for name in tasks or task_names():
        spec = get_task(name)
        log(f"{name}: expert on {len(seeds)} seeds ...")
        expert, _ = expert_figures(spec, seeds)
        results[name] = {"expert": expert}
        for check in spec.validity_checks:
            log(f"{name}: {check.label} ...")
            for label, figure in resolve(check.run)(spec, seeds).items():
                results[name][label] = with_rate(figure, len(seeds))
    return results


_BOOKKEEPING = {"successes", "trials", "rate", "wilson95", "text", "label_agreement", "mean_length", "failures",
                "success_rate", "metrics"}


def format_validity(results):
    lines = ["| task | figure | success rate [95 % CI] | other figures |", "|---|---|---|---|"]
    for task, figures in results.items():
        for label, fig in figures.items():
            # Agreement is only meaningful for the task's own expert (the others name their phases differently).
            other = [f"labeller agreement {100 * fig['label_agreement']:.1f} %"] if label == "expert" else []
            values = {**fig.get("metrics", {}), **{k: v for k, v in fig.items() if k not in _BOOKKEEPING}}
            other += [f"{k} {v:.3g}" for k, v in values.items() if isinstance(v, (int, float))]
            lines.append(f"| {task} | {label} | {fig.get('text', 'n/a')} | {'; '.join(other)} |")
    return "\n".join(lines)


# ---------------------------------------------------------------- `phaforce-bench validity`
def add_arguments(p):
    from phaforce_bench.app.options import COUNT, SEED

    p.add_argument("--episodes", type=COUNT, default=20)
    p.add_argument("--seed", type=SEED, default=1000, help="first seed (tests use other seeds)")
    p.add_argument("--tasks", nargs="*", help="default: every registered task")
    p.add_argument("--out", help="also write the figures as JSON here")


def main(args):
    import sys

    from phaforce_bench.app.options import check_seed_range, command_record, print_record
    from phaforce_bench.lib.io import check_writable

    check_seed_range(args.seed, args.episodes)
    if args.out:
        check_writable(args.out, "--out")
    tasks = args.tasks or task_names()
    for name in tasks:
        get_task(name)  # an unknown name fails here, listing the known ones, before any episode runs
    seeds = list(range(args.seed, args.seed + args.episodes))
    record = command_record(run_validity(tasks, seeds, log=lambda m: print(m, file=sys.stderr)))
    print_record(record, format_validity(record["results"]), args.out)
