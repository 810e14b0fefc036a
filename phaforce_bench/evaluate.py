"""`phaforce-bench eval`: a policy checkpoint through the slow-fast executor on a task, trial by trial.

Prints the success rate with its 95 % Wilson interval and the task's metrics, and writes one JSONL
line per trial (seed, outcome, metrics, failure reason), flushed as each trial ends.

Every trial also records `phase_reached`: the furthest of the task's declared phases that its
labeller finds in the trial's own signals (the phases are declared in execution order). A failure
reads e.g. "horizon in phase 'pick'": where in the task the policy stopped making progress.
"""

import json
from pathlib import Path

import numpy as np

from phaforce_bench.executor import ExecutorConfig, run_episode
from phaforce_bench.stats import format_rate, wilson_interval

VIDEO_CAMERA = "left"


def _write_video(path, frames, fps):
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        imageio.mimsave(path, list(frames), fps=fps) if path.suffix == ".gif" else imageio.mimsave(path, list(frames), fps=fps, macro_block_size=1)
    except (ValueError, ImportError, RuntimeError) as e:
        raise ValueError(f"cannot write video {path}: {e} (a .gif needs no extra codec)") from None


def evaluate(policy, spec, trials=20, seed=0, executor_config=None, jsonl=None, video=None, video_size=256, log=print):
    """Run `trials` episodes (trial i uses seed + i); returns the summary dict."""
    cams = tuple(policy.config.cameras) if policy.config.obs_mode == "image" else ()
    overrides = {}
    if video:
        overrides = {"camera_names": tuple(dict.fromkeys(cams + (VIDEO_CAMERA,))),
                     "camera_size": video_size if not cams else 84}
    env = spec.make_env(policy.config.obs_mode, **overrides)
    out = Path(jsonl) if jsonl else None
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("")
    results = []
    for i in range(trials):
        episode, rec = run_episode(env, spec, policy, seed + i, config=executor_config or ExecutorConfig(),
                                   record_images=bool(video) and i == 0)
        phases = spec.labeller(episode.signals, episode.geometry)[1]
        metrics = {}
        if spec.episode_metrics:
            metrics = {k: float(v) for k, v in spec.episode_metrics(episode.evaluations, phases).items()}
        reached = spec.phase_names[int(np.max(phases))]
        row = {"trial": i, "seed": seed + i, "success": bool(episode.success), "length": episode.length,
               "termination_reason": episode.termination_reason, "phase_reached": reached,
               "failure_reason": None if episode.success else f"{episode.termination_reason} in phase {reached!r}",
               "metrics": metrics}
        results.append(row)
        if out:
            with out.open("a") as f:
                f.write(json.dumps(row) + "\n")
        if video and i == 0:
            _write_video(video, episode.images[f"{VIDEO_CAMERA}_image"], fps=env.control_freq)
        log(f"trial {i} (seed {seed + i}): {'success' if row['success'] else 'failure'} in {episode.length} steps")
    env.close()
    k = sum(r["success"] for r in results)
    lo, hi = wilson_interval(k, trials)
    failed_in = {p: sum(1 for r in results if not r["success"] and r["phase_reached"] == p) for p in spec.phase_names}
    summary = {"task": spec.name, "trials": trials, "successes": k, "success_rate": k / trials, "wilson95": [lo, hi],
               "metrics": {m: float(np.nanmean([r["metrics"][m] for r in results])) for m in results[0]["metrics"]},
               "failures_by_phase_reached": {p: n for p, n in failed_in.items() if n}}
    log(f"{spec.name}: SR {format_rate(k, trials)}" + "".join(f"; {m} {v:.3g}" for m, v in summary["metrics"].items()))
    if summary["failures_by_phase_reached"]:
        log("failures by the furthest phase reached: "
            + ", ".join(f"{p} {n}" for p, n in summary["failures_by_phase_reached"].items()))
    return summary
