"""`phaforce-bench eval`: a policy checkpoint through the slow-fast executor on a task, trial by trial.

Prints the success rate with its 95 % Wilson interval and the task's metrics, and writes one JSONL
line per trial (seed, outcome, metrics, failure reason) and a summary JSON beside it.

Records say what they are. The summary and every trial line carry the run's record (`run_record`):
method, profile, task and training task, checkpoint path and SHA-256, config hash, code version, obs
mode and executor settings, so tables are built from records, never from file names. Both files are
written at the end, each by write-then-rename, with the same `run_id`; while the trials run, lines go
to `.<name>.partial` beside them, so a killed or failed evaluation leaves the previous results whole.

Every trial also records `phase_reached`: the furthest of the task's declared phases that its
labeller finds in the trial's own signals (the phases are declared in execution order). A failure
reads e.g. "horizon in phase 'pick'": where in the task the policy stopped making progress.
"""

import dataclasses
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from phaforce_bench.lib.checks import check_int
from phaforce_bench.lib.constants import DEFAULT_CAMERAS
from phaforce_bench.core.executor import EXECUTOR_VERSION, ExecutorConfig, run_episode
from phaforce_bench.lib.io import atomic_write_json, atomic_write_text, check_writable
from phaforce_bench.lib.stats import format_rate, wilson_interval
from phaforce_bench.lib.version import code_version
from phaforce_bench.reporting.video import annotated_frames, write_video



def file_sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def config_hash(config):
    """SHA-256 (first 16 hex digits) of the config's canonical JSON: equal configs, equal hashes."""
    text = json.dumps(config.to_dict(), sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_record(policy, spec, executor_config, checkpoint=None, meta=None, env_overrides=None):
    """What an evaluation is: the method, profile, tasks, checkpoint, config, code and executor settings, and the
    environment parameters changed from the task's (a sweep's point)."""
    meta = meta or {}
    trained = policy.task.signature() if policy.task is not None else {}
    record = {
        "method": policy.name,
        "profile": meta.get("profile"),
        "task": spec.name,
        "task_version": spec.version,
        "train_task": meta.get("train_task") or trained.get("name") or spec.demo_task,
        "checkpoint": str(checkpoint) if checkpoint else None,
        "checkpoint_sha256": file_sha256(checkpoint) if checkpoint else None,
        "config_hash": config_hash(policy.config),
        "code_version": code_version(),
        "obs_mode": policy.config.obs_mode,
        "executor": dataclasses.asdict(executor_config),
        "executor_version": EXECUTOR_VERSION,
        "inference_steps": sorted({head.inference_steps for head in policy.diffusion_heads()}),  # DDIM steps
    }
    if env_overrides:
        record["env_overrides"] = dict(env_overrides)
    # The run's identity (what an interrupted evaluation must share to be resumed) is everything but the code
    # version: recorded, not keyed, as in the runner; a commit between two sessions would otherwise restart a
    # half-done evaluation. Each trial line keeps the record, code version included, it was run under.
    identity = {k: v for k, v in record.items() if k != "code_version"}
    record["run_id"] = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:12]
    return record


def summary_path(jsonl):
    return Path(jsonl).with_suffix(".summary.json")


def _histograms(spec, evaluations, phases):
    """{name: counts per bin} of the task's per-step series (TaskSpec.histograms / episode_series); {} if none."""
    if not spec.histograms or spec.episode_series is None:
        return {}
    series = spec.episode_series(evaluations, phases)
    return {name: np.histogram(np.clip(series[name], edges[0], None), bins=np.asarray(edges))[0].astype(int).tolist()
            for name, edges in spec.histograms.items()}


def _resumable_trials(partial, record, seed, trials, log):
    """The leading trials of `partial` (an interrupted evaluation's progress file) that this evaluation would
    produce: same run record, trial i with seed + i. A torn last line (a kill mid-write) ends the list."""
    if not partial.exists():
        return []
    rows = []
    for i, line in enumerate(partial.read_text().splitlines()[:trials]):
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            break
        if row.get("run", {}).get("run_id") != record["run_id"] or row.get("trial") != i or row.get("seed") != seed + i:
            if not rows:
                log(f"{partial}: the progress of another evaluation (run, seeds): starting over")
            break
        rows.append(row)
    return rows


def evaluate(policy, spec, trials=20, seed=0, executor_config=None, jsonl=None, video=None, video_size=256, log=print,
             checkpoint=None, meta=None, header=None, resume=False, env_overrides=None):
    """Run `trials` episodes (trial i uses seed + i); returns the summary dict.

    jsonl: write the per-trial lines there and the summary (with `header`, e.g. date, command and
    machine, and the run record) to <jsonl stem>.summary.json. checkpoint / meta: where the policy
    came from and its checkpoint's meta (profile, training task), for the record.
    resume: reuse the trials an interrupted evaluation of the same run (same run record: checkpoint,
    config, task and executor; the code version may differ, each trial records its own) left in its progress file; each trial is seeded on its own, so the
    result equals an uninterrupted evaluation.
    env_overrides: environment parameters set on top of the task's (e.g. {"board_raise": 0.02}), recorded.
    """
    trials = check_int("trials", trials, lo=1)
    seed = check_int("seed", seed, lo=0)
    executor_config = executor_config or ExecutorConfig()
    if policy.task is not None:
        spec.check_policy_task(policy.task.signature())
    out = Path(jsonl) if jsonl else None
    if out:
        check_writable(out, "--out")
        check_writable(summary_path(out), "the summary")
    if video:
        check_writable(video, "--video")
    env_overrides = dict(env_overrides or {})
    spec.check_env_overrides(env_overrides)
    record = run_record(policy, spec, executor_config, checkpoint, meta, env_overrides)

    cams = tuple(policy.config.cameras) if policy.config.obs_mode == "image" else ()
    overrides = {}
    if video:  # the three cameras (the policy's own size where it sees them)
        overrides = {"camera_names": tuple(dict.fromkeys(cams + DEFAULT_CAMERAS)),
                     "camera_size": video_size if not cams else 84}
    env = spec.make_env(policy.config.obs_mode, **env_overrides, **overrides)
    partial = out.with_name(f".{out.name}.partial") if out else None
    results = _resumable_trials(partial, record, seed, trials, log) if resume and partial else []
    lines = [json.dumps(r) for r in results]
    if results:
        log(f"resuming after {len(results)} finished trials of {partial}")
    try:
        if partial:
            partial.parent.mkdir(parents=True, exist_ok=True)
            partial.write_text("".join(line + "\n" for line in lines))
        for i in range(len(results), trials):
            episode, rec = run_episode(env, spec, policy, seed + i, config=executor_config,
                                       record_images=bool(video) and i == 0)
            phases = spec.labeller(episode.signals, episode.geometry)[1]
            metrics = {}
            if spec.episode_metrics:
                metrics = {k: float(v) for k, v in spec.episode_metrics(episode.evaluations, phases).items()}
            reached = spec.phase_names[int(np.max(phases))]
            row = {"trial": i, "seed": seed + i, "success": bool(episode.success), "length": episode.length,
                   "termination_reason": episode.termination_reason, "phase_reached": reached,
                   "failure_reason": None if episode.success else f"{episode.termination_reason} in phase {reached!r}",
                   "failure_mode": (spec.failure_mode(episode.evaluations, phases)
                                    if spec.failure_mode and not episode.success else None),
                   "metrics": metrics, "histograms": _histograms(spec, episode.evaluations, phases), "run": record}
            results.append(row)
            lines.append(json.dumps(row))
            if partial:  # progress a reader can follow; the results file is written only at the end
                with partial.open("a") as f:
                    f.write(lines[-1] + "\n")
            if video and i == 0:
                names = [spec.phase_names[int(k)] for k in phases]
                beliefs = rec["phase_belief"][:episode.length]
                believed = ([spec.phase_names[int(np.argmax(b))] for b in beliefs]
                            if all(b is not None for b in beliefs) else None)
                frames = annotated_frames({c: episode.images[f"{c}_image"] for c in DEFAULT_CAMERAS}, names,
                                          episode.signals["wrench"][:, 2], believed, fps=env.control_freq)
                write_video(video, frames, fps=env.control_freq)
            log(f"trial {i} (seed {seed + i}): {'success' if row['success'] else 'failure'} in {episode.length} steps")
    finally:
        env.close()
    k = sum(r["success"] for r in results)
    lo, hi = wilson_interval(k, trials)
    failed_in = {p: sum(1 for r in results if not r["success"] and r["phase_reached"] == p) for p in spec.phase_names}
    summary = {"task": spec.name, "trials": trials, "successes": k, "success_rate": k / trials, "wilson95": [lo, hi],
               "metrics": {m: float(np.nanmean([r["metrics"][m] for r in results])) for m in results[0]["metrics"]},
               "failures_by_phase_reached": {p: n for p, n in failed_in.items() if n}}
    if spec.histograms:  # the trials' per-step distributions, summed (e.g. F_n while wiping)
        summary["histograms"] = {name: {"edges": list(edges), "counts": np.sum(
            [r["histograms"][name] for r in results], axis=0).astype(int).tolist()} for name, edges in spec.histograms.items()}
    if spec.failure_modes:  # the task's own classification of its failed trials (e.g. the plug-in modes)
        summary["failure_modes"] = {m: sum(1 for r in results if r["failure_mode"] == m) for m in spec.failure_modes}
    if out:
        atomic_write_text(out, "\n".join(lines) + "\n")
        atomic_write_json(summary_path(out), {**(header or {}), "run": record, "results": summary})
        os.unlink(partial)
    log(f"{spec.name}: SR {format_rate(k, trials)}" + "".join(f"; {m} {v:.3g}" for m, v in summary["metrics"].items()))
    if summary["failures_by_phase_reached"]:
        log("failures by the furthest phase reached: "
            + ", ".join(f"{p} {n}" for p, n in summary["failures_by_phase_reached"].items()))
    return summary


# ---------------------------------------------------------------- `phaforce-bench eval`
def add_arguments(p):
    from phaforce_bench.app.options import COUNT, SEED, add_import_option, config_override

    p.add_argument("--checkpoint", required=True)
    p.add_argument("--task", required=True)
    p.add_argument("--trials", type=COUNT, default=20)
    p.add_argument("--seed", type=SEED, default=0, help="trial i uses seed S + i")
    p.add_argument("--latency", type=SEED, default=3, help="simulated planner latency L in control steps")
    p.add_argument("--inference-steps", type=COUNT, help="DDIM steps per planning call (default: the config's, "
                                                         "the paper's 10)")
    p.add_argument("--video", help="write the first trial's video here (.mp4 or .gif): the three cameras, the "
                                   "labelled and the believed phase, F_n")
    p.add_argument("--out", help="per-trial JSONL (default: beside the checkpoint)")
    p.add_argument("--resume", action="store_true", help="reuse the finished trials an interrupted evaluation of "
                                                         "the same run left (its .partial progress file)")
    p.add_argument("--env", action="append", default=[], type=config_override, metavar="KEY=VALUE",
                   help="set an environment parameter on top of the task's, e.g. --env board_raise=0.02 (recorded)")
    add_import_option(p)


def main(args):
    from phaforce_bench.app.options import command_record, run_imports
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    run_imports(args)
    spec = get_task(args.task)
    jsonl = args.out or str(Path(args.checkpoint).with_name(f"eval_{spec.name}_seed{args.seed}.jsonl"))
    check_writable(jsonl, "--out")
    policy, meta = load_policy(args.checkpoint, task=spec)  # refuses a task with other phases
    if args.inference_steps is not None:
        policy.set_inference_steps(args.inference_steps)
    header = {k: v for k, v in command_record(None).items() if k != "results"}
    evaluate(policy, spec, trials=args.trials, seed=args.seed, jsonl=jsonl, video=args.video,
             executor_config=ExecutorConfig(latency_steps=args.latency), checkpoint=args.checkpoint, meta=meta,
             header=header, resume=args.resume, env_overrides=dict(args.env))
    print(f"wrote {jsonl} and {summary_path(jsonl)}")
