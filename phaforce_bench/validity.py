"""Benchmark validity figures: the expert solves every task, and force is necessary.

`phaforce-bench validity --episodes 20 --seed 1000` runs, on seeds the tests do not use:
- every task's scripted expert (success rate, 95 % Wilson interval, labeller/expert agreement);
- plug-in tasks: a blind expert that inserts straight down at the perceived socket pose;
- drawer: a stiff expert that pulls along the perceived axis without lateral compliance;
- wipe-ood: the ID expert's nominal trajectory replayed open loop on the raised board, and the same
  trajectory with the wiping teacher as the Fast corrector (phase-routed, contact-gated).
Figures go to BENCHMARKS.md with the command, date and machine.
"""

import numpy as np

from phaforce_bench.rollout import label_agreement, rollout_expert
from phaforce_bench.registry import get_task
from phaforce_bench.stats import format_rate, wilson_interval


def _rate(successes, trials):
    lo, hi = wilson_interval(successes, trials)
    return {"successes": int(successes), "trials": int(trials), "rate": successes / trials, "wilson95": [lo, hi],
            "text": format_rate(successes, trials)}


def expert_figures(spec, seeds, expert=None, env=None):
    """Run `expert` (default: the task's) on `seeds`; success rate, agreement, metric means, failures."""
    from dataclasses import replace

    run_spec = spec if expert is None else replace(spec, expert=expert)
    env = env or spec.make_env("state")
    episodes = [rollout_expert(env, run_spec, s, record_images=False) for s in seeds]
    out = _rate(sum(e.success for e in episodes), len(episodes))
    out["label_agreement"] = float(np.mean([label_agreement(spec, e) for e in episodes]))
    out["mean_length"] = float(np.mean([e.length for e in episodes]))
    out["failures"] = {int(e.seed): e.termination_reason for e in episodes if not e.success}
    if spec.episode_metrics:
        per = [spec.episode_metrics(e.evaluations, spec.labeller(e.signals, e.geometry)[1]) for e in episodes]
        out["metrics"] = {k: float(np.nanmean([p[k] for p in per])) for k in per[0]}
    return out, episodes


def _blind_insertion(spec, seeds):
    from robosuite_tasks.experts.plug_in_expert import BlindInsertionExpert

    out, _ = expert_figures(spec, seeds, expert=lambda env, rng: BlindInsertionExpert(env, rng))
    return out


def _stiff_drawer(spec, seeds):
    from robosuite_tasks.experts.drawer_expert import DrawerExpert

    out, episodes = expert_figures(spec, seeds, expert=lambda env, rng: DrawerExpert(env, rng, compliant=False))
    per = [spec.episode_metrics(e.evaluations, e.expert_phase) for e in episodes]
    out["jammed"] = int(sum(bool(p["jammed"]) for p in per))
    return out


def _ood_replays(spec, seeds):
    from phaforce_bench.teacher_replay import shift_replay_figures

    figs = shift_replay_figures(get_task("wipe-id"), spec, seeds)
    n = len(seeds)
    for fig in figs.values():
        fig.update(_rate(round(fig["success_rate"] * n), n))
    return figs


# task name -> [(figure label, function(spec, seeds) -> dict)]
EXTRA_CHECKS = {
    "charger": [("blind insertion (no force feedback)", _blind_insertion)],
    "usb": [("blind insertion (no force feedback)", _blind_insertion)],
    "drawer": [("stiff pull (no lateral compliance)", _stiff_drawer)],
    "wipe-ood": [("ID nominal replayed open loop / with the wiping teacher as Fast corrector", _ood_replays)],
}


def run_validity(tasks, seeds, log=print):
    results = {}
    for name in tasks:
        spec = get_task(name)
        log(f"{name}: expert on {len(seeds)} seeds ...")
        expert, _ = expert_figures(spec, seeds)
        results[name] = {"expert": expert}
        for label, check in EXTRA_CHECKS.get(name, []):
            log(f"{name}: {label} ...")
            fig = check(spec, seeds)
            if "open_loop" in fig:  # one check, two figures
                results[name]["ID nominal replayed open loop"] = fig["open_loop"]
                results[name]["ID nominal + wiping teacher as Fast corrector"] = fig["teacher"]
            else:
                results[name][label] = fig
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
