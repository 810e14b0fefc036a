"""`phaforce-bench eval`: a policy checkpoint through the slow-fast executor on a task, trial by trial.

Prints the success rate with its 95 % Wilson interval and the task's metrics, and writes one JSONL
line per trial (seed, outcome, metrics, failure reason) and a summary JSON beside it.

    evaluate()   check the arguments -> the run record -> the env -> resume -> per trial: run_episode, score,
                 progress, video -> summarise -> write
    workers      `--workers N`: the trials run in N spawned processes, each with its own env and its own copy of
                 the policy (rebuilt from a checkpoint, the task by its registered name), one torch thread
                 each; the rows come back in seed order, so the records are those of one process (each trial
                 is seeded on its own: core.executor.run_episode)
    the parts    phaforce_bench.core.scoring.score_trial (a trial's row), phaforce_bench.reporting.summary
                 (summarise, the summary file's format and name), phaforce_bench.app.records (run record,
                 progress file, resume, the final write-then-rename)

Every trial also records `phase_reached`: the furthest of the task's declared phases that its
labeller finds in the trial's own signals (the phases are declared in execution order). A failure
reads e.g. "horizon in phase 'pick'": where in the task the policy stopped making progress.
"""

import tempfile
from contextlib import closing
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from phaforce_bench.app.records import TrialRecords, run_record
from phaforce_bench.core.executor import ExecutorConfig, run_episode
from phaforce_bench.core.scoring import episode_phases, score_trial
from phaforce_bench.lib.checks import check_int
from phaforce_bench.lib.constants import DEFAULT_CAMERAS
from phaforce_bench.lib.io import check_writable
from phaforce_bench.lib.stats import format_rate
from phaforce_bench.reporting.summary import summarise, summary_path
from phaforce_bench.reporting.video import annotated_frames, check_video_path, write_video


def _check_outputs(policy, spec, jsonl, video):
    """Refuse, before any work, a policy trained on other phases and an output that cannot be written."""
    if policy.task is not None:
        spec.check_policy_task(policy.task.signature())
    if jsonl:
        check_writable(jsonl, "--out")
        check_writable(summary_path(jsonl), "the summary")
    if video:
        check_video_path(video, "--video")
        check_writable(video, "--video")


def _make_env(spec, policy, env_overrides, video, video_size):
    """The task's env in the policy's obs mode; with a video, rendering the three cameras (the policy's own size
    where it sees them)."""
    cams = tuple(policy.config.cameras) if policy.config.obs_mode == "image" else ()
    overrides = {}
    if video:
        overrides = {"camera_names": tuple(dict.fromkeys(cams + DEFAULT_CAMERAS)),
                     "camera_size": video_size if not cams else 84}
    return spec.make_env(policy.config.obs_mode, **env_overrides, **overrides)


def _write_video(video, spec, episode, executor_steps, phases, fps):
    """The trial's three cameras with the labelled phase, the believed one (methods that have a belief) and F_z."""
    names = [spec.phase_names[int(k)] for k in phases]
    beliefs = executor_steps["phase_belief"][:episode.length]
    believed = ([spec.phase_names[int(np.argmax(b))] for b in beliefs]
                if all(b is not None for b in beliefs) else None)
    frames = annotated_frames({c: episode.images[f"{c}_image"] for c in DEFAULT_CAMERAS}, names,
                              episode.signals["wrench"][:, 2], believed, fps=fps)
    write_video(video, frames, fps=fps)


def _run_trial(env, spec, policy, i, seed, executor_config, early_stop, video, record):
    """Trial i (seed + i): its record row and its log line; the video of trial 0 where asked for."""
    with_video = bool(video) and i == 0
    episode, executor_steps = run_episode(env, spec, policy, seed + i, config=executor_config,
                                          record_images=with_video, early_stop=early_stop)
    phases = episode_phases(spec, episode)
    row = {**score_trial(spec, episode, i, seed + i, phases), "run": record}
    if with_video:
        _write_video(video, spec, episode, executor_steps, phases, env.control_freq)
    return row, f"trial {i} (seed {seed + i}): {'success' if episode.success else 'failure'} in {episode.length} steps"


def _trials_here(policy, spec, indices, make_env_args, trial_args):
    """Yield (row, log line) of the trials `indices`, one after another in this process, on one env."""
    env = _make_env(spec, policy, *make_env_args)
    try:
        for i in indices:
            yield _run_trial(env, spec, policy, i, *trial_args)
    finally:
        env.close()


# One worker process's state, set up at its first trial: its env, policy and the trials' options. (Not a pool
# initializer: an error there breaks the pool and loses its message; in a trial it reaches the caller as raised.)
_WORKER = {}


def _start_worker(policy_file, task_name, signature, inference_steps, imports, make_env_args, trial_args):
    import importlib

    import torch

    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    torch.set_num_threads(1)  # N processes on N cores: one thread each (two threads each slow both tenfold)
    for module in imports:
        importlib.import_module(module)
    spec = get_task(task_name)
    if spec.signature() != signature:
        raise ValueError(f"eval --workers: the task registered as {task_name!r} in a worker process is not the one "
                         f"being evaluated (its version, phases or subspaces differ); a task changed in the calling process "
                         f"cannot run in workers: use workers=1")
    policy, _ = load_policy(policy_file, task=spec)
    for head, steps in zip(policy.diffusion_heads(), inference_steps):
        head.inference_steps = steps
    _WORKER.update(spec=spec, policy=policy, env=_make_env(spec, policy, *make_env_args), args=trial_args)


def _worker_trial(i, setup):
    if not _WORKER:
        _start_worker(*setup)
    w = _WORKER
    return _run_trial(w["env"], w["spec"], w["policy"], i, *w["args"])


def _trials_in_workers(policy, spec, indices, workers, imports, make_env_args, trial_args):
    """Yield (row, log line) of the trials `indices`, in their order, from `workers` spawned processes. The policy
    travels as a checkpoint (save_policy -> load_policy, the checkpoint's own round trip), the task by its name."""
    from phaforce_bench.core.policy import save_policy

    with tempfile.TemporaryDirectory(prefix="phaforce-eval-") as tmp:
        policy_file = Path(tmp) / "policy.pt"
        save_policy(policy, policy_file)
        steps = [head.inference_steps for head in policy.diffusion_heads()]
        init = (str(policy_file), spec.name, spec.signature(), steps, tuple(imports), make_env_args, trial_args)
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
        try:
            yield from pool.map(_worker_trial, indices, [init] * len(indices))
        finally:  # on an error, the trials not started are dropped rather than run
            pool.shutdown(cancel_futures=True)


def _log_summary(summary, log):
    log(f"{summary['task']}: SR {format_rate(summary['successes'], summary['trials'])}"
        + "".join(f"; {m} {v:.3g}" for m, v in summary["metrics"].items()))
    if summary["failures_by_phase_reached"]:
        log("failures by the furthest phase reached: "
            + ", ".join(f"{p} {n}" for p, n in summary["failures_by_phase_reached"].items()))


def evaluate(policy, spec, trials=20, seed=0, executor_config=None, jsonl=None, video=None, video_size=256, log=print,
             checkpoint=None, meta=None, header=None, resume=False, env_overrides=None, early_stop=True, workers=1,
             imports=()):
    """Run `trials` episodes (trial i uses seed + i); returns the summary dict.

    Protocol v3 (core.executor.run_episode): a trial succeeds when the task's success condition has held for 0.5 s,
    and ends there. early_stop=False (`--no-early-stop`, a diagnostic) runs every trial to the horizon and counts
    the state at the end, the protocol before v3; the records say which (run record "protocol").

    jsonl: write the per-trial lines there and the summary (with `header`, e.g. date, command and
    machine, and the run record) to <jsonl stem>.summary.json. checkpoint / meta: where the policy
    came from and its checkpoint's meta (profile, training task), for the record.
    resume: reuse the trials an interrupted evaluation of the same run (same run record: checkpoint,
    config, task and executor; the code version may differ, each trial records its own) left in its progress
    file; each trial is seeded on its own, so the result equals an uninterrupted evaluation.
    env_overrides: environment parameters set on top of the task's (e.g. {"board_raise": 0.02}): parameters its
    environment declares, checked and typed (TaskSpec.check_env_overrides); the typed values are recorded.
    workers: run the trials in that many spawned processes (module docstring); the records are the same as one
    process's. The task must be registered by name in a fresh process: packaged, or by `imports` (module names
    the workers import first, as --import does).
    """
    trials = check_int("trials", trials, lo=1)
    seed = check_int("seed", seed, lo=0)
    workers = check_int("workers", workers, lo=1)
    executor_config = executor_config or ExecutorConfig()
    env_overrides = spec.check_env_overrides(env_overrides or {})
    _check_outputs(policy, spec, jsonl, video)
    record = run_record(policy, spec, executor_config, checkpoint, meta, env_overrides, early_stop)
    records = TrialRecords(jsonl, record, log)

    rows = records.resume(seed, trials) if resume else []
    records.start(rows)
    todo = range(len(rows), trials)
    make_env_args, trial_args = (env_overrides, video, video_size), (seed, executor_config, early_stop, video, record)
    if workers > 1 and len(todo) > 1:
        done = _trials_in_workers(policy, spec, todo, min(workers, len(todo)), imports, make_env_args, trial_args)
    else:
        done = _trials_here(policy, spec, todo, make_env_args, trial_args)
    with closing(done):  # the env closed, the workers stopped, whatever happens to a trial
        for row, line in done:
            rows.append(row)
            records.add(row)
            log(line)
    summary = summarise(rows, spec)
    records.finish(rows, summary, header)
    _log_summary(summary, log)
    return summary


# ---------------------------------------------------------------- `phaforce-bench eval`
def add_arguments(p):
    from phaforce_bench.app.options import COUNT, NON_NEGATIVE, SEED, add_import_option, config_override

    p.add_argument("--checkpoint", required=True)
    p.add_argument("--task", required=True)
    p.add_argument("--trials", type=COUNT, default=20)
    p.add_argument("--seed", type=SEED, default=0, help="trial i uses seed S + i")
    p.add_argument("--latency", type=NON_NEGATIVE, default=3, help="simulated planner latency L in control steps")
    p.add_argument("--inference-steps", type=COUNT, help="DDIM steps per planning call (default: the config's, "
                                                         "the paper's 10)")
    p.add_argument("--video", help="write the first trial's video here (.mp4 or .gif): the three cameras, the "
                                   "labelled and the believed phase, F_n")
    p.add_argument("--out", help="per-trial JSONL (default: beside the checkpoint)")
    p.add_argument("--workers", type=COUNT, default=1,
                   help="run the trials in N processes, one thread each (the same records as one process)")
    p.add_argument("--resume", action="store_true", help="reuse the finished trials an interrupted evaluation of "
                                                         "the same run left (its .partial progress file)")
    p.add_argument("--env", action="append", default=[], type=config_override, metavar="KEY=VALUE",
                   help="set a parameter the task's environment declares, e.g. --env board_raise=0.02 (checked "
                        "before any work, recorded); an unknown KEY's error lists them")
    p.add_argument("--no-early-stop", dest="early_stop", action="store_false",
                   help="a diagnostic: run every trial to the horizon and count the state at its end (the protocol "
                        "before v3) instead of ending it once success has held for 0.5 s; recorded")
    add_import_option(p)


def main(args):
    from phaforce_bench.app.options import check_seed_range, command_record, run_imports
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    run_imports(args)
    if args.video:
        check_video_path(args.video, "--video")  # before loading the policy; evaluate() checks it again
    check_seed_range(args.seed, args.trials)
    spec = get_task(args.task)
    env = spec.check_env_overrides(dict(args.env))  # before the checkpoint loads
    jsonl = args.out or str(Path(args.checkpoint).with_name(f"eval_{spec.name}_seed{args.seed}.jsonl"))
    check_writable(jsonl, "--out")
    policy, meta = load_policy(args.checkpoint, task=spec)  # refuses a task with other phases
    if args.inference_steps is not None:
        policy.set_inference_steps(args.inference_steps)
    header = {k: v for k, v in command_record(None).items() if k != "results"}
    evaluate(policy, spec, trials=args.trials, seed=args.seed, jsonl=jsonl, video=args.video,
             executor_config=ExecutorConfig(latency_steps=args.latency), checkpoint=args.checkpoint, meta=meta,
             header=header, resume=args.resume, env_overrides=env, early_stop=args.early_stop,
             workers=args.workers, imports=args.imports)
    print(f"wrote {jsonl} and {summary_path(jsonl)}")
