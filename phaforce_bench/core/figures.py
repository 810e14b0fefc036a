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


# The field's headroom (evaluation protocol v3): a horizon the slowest expert nearly fills tests speed, not the task.
HEADROOM_OVER_MEDIAN = 2.0  # the horizon is at least twice the expert's median episode ...
HEADROOM_OVER_LONGEST = 1.3  # ... and 1.3 times its longest, over the demonstration seeds
LENGTH_CAP_FACTOR = 3  # experts run to 3x the task's horizon when measured: a slow one is not cut at the horizon


def headroom_horizon(lengths):
    """The shortest horizon (control steps, in whole seconds at f_c) with the headroom over expert episodes of these
    lengths: >= HEADROOM_OVER_MEDIAN x the median and >= HEADROOM_OVER_LONGEST x the longest."""
    from phaforce_bench.lib.constants import CONTROL_FREQ

    need = max(HEADROOM_OVER_MEDIAN * float(np.median(lengths)), HEADROOM_OVER_LONGEST * float(np.max(lengths)))
    return int(np.ceil(need / CONTROL_FREQ - 1e-9)) * CONTROL_FREQ


def expert_lengths(spec, seeds, horizon=None):
    """The task's expert on `seeds`, run past the horizon (to LENGTH_CAP_FACTOR x it): its successful episodes'
    lengths (control steps; min, median, max and all of them), the seeds it did not finish, and the horizon the
    headroom rule asks over its demonstrations, the successful episodes within `horizon` (default the task's: a
    longer episode is not a demonstration, collect retries its seed), with the episodes beyond it counted."""
    horizon = horizon or spec.horizon
    cap = LENGTH_CAP_FACTOR * horizon
    env = spec.make_env("state", horizon=cap)
    episodes = [rollout_expert(env, spec, s, record_images=False, max_steps=cap) for s in seeds]
    lengths = sorted(e.length for e in episodes if e.success)
    demos = [n for n in lengths if n <= horizon]
    out = {"seeds": [int(seeds[0]), int(seeds[-1])], "episodes": len(episodes), "successes": len(lengths),
           "unfinished": {int(e.seed): e.termination_reason for e in episodes if not e.success},
           "horizon": horizon, "lengths": lengths, "beyond_horizon": len(lengths) - len(demos)}
    if demos:
        out.update(min=int(demos[0]), median=float(np.median(demos)), max=int(demos[-1]),
                   headroom_horizon=headroom_horizon(demos))
    return out
