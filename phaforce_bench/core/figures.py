"""Validity figures of scripted runs over seeds: success rate with its 95 % Wilson interval, labeller agreement,
episode length, failures and the task's metric means.

Library code shared by `phaforce_bench.app.validity` (the expert of every task) and the validity checks the
tasks declare (`TaskSpec.validity_checks`, e.g. another expert on the same seeds).
"""

from dataclasses import replace

import numpy as np

from phaforce_bench.core.rollout import label_agreement, rollout_expert
from phaforce_bench.lib.stats import format_rate, wilson_interval


def rate_figures(successes, trials):
    """successes, trials, rate, wilson95 [lo, hi] and text ("85 % [64, 95] (17/20)")."""
    lo, hi = wilson_interval(successes, trials)
    return {"successes": int(successes), "trials": int(trials), "rate": successes / trials, "wilson95": [lo, hi],
            "text": format_rate(successes, trials)}


def expert_figures(spec, seeds, expert=None, env=None):
    """Run `expert` (default: the task's) on `seeds`; success rate, agreement, metric means, failures.

    expert: (env, rng) -> scripted expert, or its "module:attr" reference. Returns (figures, episodes).
    """
    run_spec = spec if expert is None else replace(spec, expert=expert)
    env = env or spec.make_env("state")
    episodes = [rollout_expert(env, run_spec, s, record_images=False) for s in seeds]
    out = rate_figures(sum(e.success for e in episodes), len(episodes))
    out["label_agreement"] = float(np.mean([label_agreement(spec, e) for e in episodes]))
    out["mean_length"] = float(np.mean([e.length for e in episodes]))
    out["failures"] = {int(e.seed): e.termination_reason for e in episodes if not e.success}
    if spec.episode_metrics:
        per = [spec.episode_metrics(e.evaluations, spec.labeller(e.signals, e.geometry)[1]) for e in episodes]
        out["metrics"] = {k: float(np.nanmean([p[k] for p in per])) for k in per[0]}
    return out, episodes
