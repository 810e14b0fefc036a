"""Benchmark validity figures: the expert solves every task, and force is necessary.

`phaforce-bench validity --episodes 20 --seed 1000` runs, for every task (on seeds the tests do not
use), its scripted expert (success rate, 95 % Wilson interval, labeller/expert agreement, metric
means) and then the validity checks the task declares (`TaskSpec.validity_checks`: e.g. a blind
plug-in expert, a stiff drawer pull, the wipe-ood replays of the ID demonstrations). The checks live
with their tasks and are imported by reference; nothing here names a task. Figures go to
BENCHMARKS.md with the command, date and machine.
"""

from phaforce_bench.figures import expert_figures, rate_figures
from phaforce_bench.refs import resolve
from phaforce_bench.registry import get_task, task_names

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
