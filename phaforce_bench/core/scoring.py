"""A trial's score: what one executor episode (phaforce_bench.core.rollout.Episode) counts as, by its TaskSpec.

    row = score_trial(spec, episode, trial=0, seed=1000)
    # {"trial", "seed", "success", "success_step", "success_at_end", "length", "termination_reason",
    #  "phase_reached", "failure_reason", "failure_mode", "metrics", "histograms", "funnel"}: an `eval` JSONL
    #  line less its run record, in this key order

success: protocol v3's, the task's success condition held for 0.5 s (the episode ends there), or with
--no-early-stop the state at the horizon; success_step: the step at which that hold completed (None: never);
success_at_end: whether the condition held at the episode's last step (the count before v3).

The one place a trial is scored: `phaforce-bench eval`, the runner and the diagnostics read an episode the same way.
Everything comes from the episode's own signals and evaluate() dicts through the task's declaration: the labeller's
phases, the furthest phase reached (the phases are declared in execution order), the task's episode metrics,
failure mode, per-step histograms and funnel (the first step of each milestone).
"""

import numpy as np


def episode_phases(spec, episode):
    """(T,) the labeller's phase index per step, from the episode's recorded signals and true geometry."""
    return spec.labeller(episode.signals, episode.geometry)[1]


def trial_histograms(spec, evaluations, phases):
    """{name: counts per bin} of the task's per-step series (TaskSpec.histograms / episode_series); {} if none."""
    if not spec.histograms or spec.episode_series is None:
        return {}
    series = spec.episode_series(evaluations, phases)
    # values below the first edge fall in the first bin rather than outside the histogram
    return {name: np.histogram(np.clip(series[name], edges[0], None), bins=np.asarray(edges))[0].astype(int).tolist()
            for name, edges in spec.histograms.items()}


def trial_funnel(spec, evaluations):
    """{milestone: the first step (0-based) at which it held, None if never} of the task's funnel; {} if none."""
    return {m.name: next((t for t, e in enumerate(evaluations) if m.reached(e)), None) for m in spec.funnel}


def score_trial(spec, episode, trial, seed, phases=None):
    """The row of trial `trial` (seeded `seed`) that `episode` scores on `spec`: success, length, termination and
    failure reason, the furthest phase reached, the task's failure mode (failures only), metrics and histograms.

    phases: the labeller's phases of the episode (episode_phases), where the caller already has them."""
    phases = episode_phases(spec, episode) if phases is None else phases
    metrics = {}
    if spec.episode_metrics:
        metrics = {k: float(v) for k, v in spec.episode_metrics(episode.evaluations, phases).items()}
    reached = spec.phase_names[int(np.max(phases))]
    return {"trial": trial, "seed": seed, "success": bool(episode.success), "success_step": episode.success_step,
            "success_at_end": bool(episode.evaluations[-1]["success"]) if episode.evaluations else False,
            "length": episode.length,
            "termination_reason": episode.termination_reason, "phase_reached": reached,
            "failure_reason": None if episode.success else f"{episode.termination_reason} in phase {reached!r}",
            "failure_mode": (spec.failure_mode(episode.evaluations, phases)
                             if spec.failure_mode and not episode.success else None),
            "metrics": metrics, "histograms": trial_histograms(spec, episode.evaluations, phases),
            "funnel": trial_funnel(spec, episode.evaluations)}
