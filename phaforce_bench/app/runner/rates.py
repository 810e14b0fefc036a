"""Where the runner's ETA comes from: this machine's own rates, never another machine's.

A job's estimate (scheduler.Progress) is its size (Job.work) times the seconds per unit of work of, in order:
  1. the jobs of its kind and method this run has finished, and those the folder's run.json records from earlier
     sessions on this machine (report.recorded_durations keeps a session only where `same_machine` holds: the
     same CPU model, family, model number, stepping and core count; a session of another machine, or one whose
     record names no CPU family, is left out);
  2. else a calibration (`calibrate`): a few seconds' measurement on this machine, before the run, of what each job
     is made of (an environment's control step, a training step of each stage of the method's network under the
     profile, a planning call and a corrector call), scaled by the job's size;
  3. else a first guess of its kind (scheduler.FIRST_GUESS_S).

The calibration's factors (JOB_FACTORS) are ratios of a whole job's time to what the calibration times of it (an
expert collection's episodes end before the horizon, an evaluation's trials end at success, a training validates
and writes checkpoints): properties of the jobs, not of a machine, so one machine's run sets them for any other.
They were fitted on the committed quick run's per-job times (results/quick/run.json) against this calibration
on the project's 2-core machine, except the video's, which no committed run times. The calibration reads CPU time, not wall time, and the fastest of its repeats: on a shared machine the
neighbours' load would otherwise be counted as this machine's slowness.
"""

import re
import tempfile
import time
from pathlib import Path

import numpy as np

# A whole job's seconds over the calibration's estimate of its inner work, and the seconds it takes whatever its
# size (start-up: imports, building the environment or the network, loading the data).
JOB_FACTORS = {
    "collect": (0.3, 6.0),  # episodes end at success, well before the horizon; episode workers start
    "train": (1.1, 6.0),  # validation, EMA and checkpoints beside the steps; the dataset load
    "eval": (0.4, 6.0),  # trials end at success (protocol v3's early stop); the checkpoint loads
    "eval_to_horizon": (0.85, 6.0),  # an evaluation without the early stop (an early_stop=0 sweep point)
    "plot": (0.4, 8.0),  # one trial, drawn
    "video": (1.5, 8.0),  # one trial rendered from three cameras (a guess: no committed run times a video)
}
DERIVE_S = 5.0  # a variant built from a finished training (w/o Fast): a checkpoint read and written
CALIBRATION_STEPS = 10  # training steps timed per stage (the first of each is part of the start-up factor's)
ENV_STEPS = 96  # control steps timed per environment (4 s of simulated time at f_c = 24 Hz), 8 at a time

_CPU = re.compile(r"^(?P<cpu>.*\(family \d+, model \d+, stepping \d+\)), (?P<cores>\d+) cores")


def cpu_identity(machine):
    """(CPU, cores) of a machine description (lib.machine.machine_description), or None where it names no CPU
    family, model and stepping (descriptions written before it did: one CPU name can cover two generations)."""
    match = _CPU.match(machine or "")
    return (match["cpu"], int(match["cores"])) if match else None


def same_machine(machine, here=None):
    """Whether the description `machine` is of a machine like this one (its CPU identity and cores): what the
    seconds it recorded tell about this machine's."""
    if here is None:
        from phaforce_bench.lib.machine import machine_description

        here = machine_description()
    ours = cpu_identity(here)
    return ours is not None and cpu_identity(machine) == ours


def _hold_action(env):
    pos, quat = env.tcp_pose()
    return np.concatenate((pos, quat, [0.05]))


def _rollout(task, steps=ENV_STEPS):
    """(CPU seconds per control step of `task`'s environment in state mode, held still: the fastest of its chunks
    of 8 steps; the observations of that rollout: what a synthetic demonstration for the training calibration is
    made of)."""
    from phaforce_bench.core.registry import get_task

    env = get_task(task).make_env("state")
    try:
        obs = env.reset(seed=0)
        action = _hold_action(env)
        env.step(action)  # warm-up
        frames, chunks = [], []
        for _ in range(steps // 8):  # the fastest chunk: the one the neighbours slowed least
            start = time.process_time()
            for _ in range(8):
                obs = env.step(action)[0]
                frames.append({k: np.asarray(obs[k], dtype=np.float64)
                               for k in ("wrench", "tcp_pose", "gripper_width", "object_state")})
            chunks.append((time.process_time() - start) / 8)
        return min(chunks), frames
    finally:
        env.close()


def _synthetic_dataset(path, task, frames, samples):
    """A one-demonstration dataset of `task` (the layout of core.dataset) of `samples` steps, a rollout's
    observations repeated, its labels spanning the task's phases: the network sees the shapes and label ranges of
    a real one, and full batches, which is all a timing needs."""
    import h5py

    from phaforce_bench.core.registry import get_task

    spec = get_task(task)
    frames = [frames[i % len(frames)] for i in range(max(samples, len(frames)))]
    n = len(frames)
    stack = {k: np.stack([f[k] for f in frames]) for k in frames[0]}
    actions = np.concatenate((stack["tcp_pose"], stack["gripper_width"]), axis=1)
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs.update(task=spec.name, obs_mode="state", total=1)
        demo = data.create_group("demo_0")
        demo.attrs["num_samples"] = n
        demo.create_dataset("actions", data=actions)
        for key in ("wrench", "tcp_pose", "gripper_width", "object_state"):
            demo.create_dataset(f"obs/{key}", data=stack[key])
        demo.create_dataset("labels/contact", data=(np.arange(n) % 2).astype(np.uint8))
        demo.create_dataset("labels/phase", data=(np.arange(n) * spec.num_phases // n).astype(np.int64))
    return path


def _stage_steps(config, stages):
    from phaforce_bench.app.perf import STAGE_STEP_FIELDS

    return {name: getattr(config, STAGE_STEP_FIELDS.get(name, "train_steps")) for name in stages}


def _cpu_seconds(call):
    """The CPU seconds `call()` takes in this process: what a job with a core of its own spends, whatever else the
    machine runs meanwhile (a calibration's wall time on a shared machine would count its neighbours)."""
    start = time.process_time()
    call()
    return time.process_time() - start


def _training_rates(method, data, profile):
    """{stage: CPU seconds per training step} of `method` under `profile` on the dataset `data`: a batch drawn, the
    stage's loss, its backward pass over the stage's own parameters (the earlier stages' frozen, as the training
    loop does) and an optimiser step, CALIBRATION_STEPS times a stage: the fastest after the first (on a shared
    machine the fastest is the one least slowed by the neighbours)."""
    import torch
    from torch.utils.data import DataLoader

    from phaforce_bench.app.train import build_training
    from phaforce_bench.core.training.loop import select_parameters, stage_config

    setup = build_training(method, data, profile=profile)
    policy = setup.policy.train()
    stages = tuple(policy.training_stages())
    base_trainable = {name for name, p in policy.named_parameters() if p.requires_grad}
    rates = {}
    for index, stage in enumerate(stages):
        config = stage_config(setup.config, stage)
        params = select_parameters(policy, stages, index, base_trainable)  # the earlier stages frozen, as trained
        policy.begin_stage(stage.name, setup.train_data)
        optimizer = torch.optim.AdamW(params, lr=config.lr)
        loader = DataLoader(setup.train_data, batch_size=config.batch_size, shuffle=True, drop_last=True)
        batches = iter(loader)

        def step():
            nonlocal batches
            try:
                batch = next(batches)
            except StopIteration:
                batches = iter(loader)
                batch = next(batches)
            loss, _ = policy.stage_loss(stage.name, batch)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()

        rates[stage.name] = min([_cpu_seconds(step) for _ in range(CALIBRATION_STEPS)][1:])
    return rates


def _train_seconds(rates, config):
    """The calibrated seconds of a training of `config`: each stage's steps at its measured seconds per step."""
    return sum(steps * rates[name] for name, steps in _stage_steps(config, rates).items())


def _eval_step_seconds(method, profile):
    """CPU seconds per control step of `method`'s policy in an evaluation, beside the environment's: a planning call
    every control_freq / plan_freq steps and, for a method with a corrector, its call at every step (an untrained
    network of the profile's sizes, as `phaforce-bench perf` builds them, eager; the fastest of a few calls after
    one)."""
    import torch

    from phaforce_bench.app.perf import _untrained
    from phaforce_bench.core.executor import ExecutorConfig
    from phaforce_bench.core.policy.base import Chunk

    policy, obs = _untrained(method, profile, "state", False, np.random.default_rng(0))

    def fastest(call, calls):
        return min([_cpu_seconds(call) for _ in range(calls + 1)][1:])

    with torch.inference_mode():
        seconds = fastest(lambda: policy.plan(obs), 6) / ExecutorConfig().replan_every
        if policy.has_corrector:
            one = {k: v[-1:] for k, v in obs.items()}
            slow = np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0, 0.05])
            chunk = Chunk.of(policy.plan(obs))
            seconds += fastest(lambda: policy.correct(one, slow, len(chunk) - 1, chunk), 24)
    return seconds


def _estimate(kind, seconds, inner, name):
    """A job's estimate from the calibration's seconds of its inner work (kept in `inner`, where given)."""
    if inner is not None:
        inner[name] = seconds
    factor, start = JOB_FACTORS[kind]
    return start + factor * seconds


def calibrate(jobs, policy_profile, obs_mode="state", device="cpu", log=print, inner=None):
    """{job name: seconds} for `jobs` (the plan's jobs without a rate of this machine's), from timings made here and
    now: each demonstration task's environment (ENV_STEPS control steps, held still), each trained method's
    network under `policy_profile` (CALIBRATION_STEPS steps of every stage on a synthetic demonstration of the
    task), each evaluated method's planning and corrector calls; scaled by each job's size and JOB_FACTORS.
    State observations on the CPU only (an image or GPU profile's jobs are left to the first guesses); a job whose
    timing fails is left out, with the reason logged: a calibration never stops a run."""
    import torch

    if obs_mode != "state" or device != "cpu" or not jobs:
        return {}
    started, threads = time.perf_counter(), torch.get_num_threads()
    torch.set_num_threads(1)  # as every job runs (scheduler.job_settings)
    try:
        estimates = _calibrated(jobs, policy_profile, log, inner)
    finally:
        torch.set_num_threads(threads)
    log(f"calibration: {len(estimates)} of {len(jobs)} jobs estimated from this machine's timings "
        f"({time.perf_counter() - started:.0f} s)")
    return estimates


def _calibrated(jobs, policy_profile, log, inner):
    from phaforce_bench.app.train import resolved_config
    from phaforce_bench.core.registry import get_task

    step_s, frames, train_rates, eval_step = {}, {}, {}, {}
    estimates = {}

    def env_of(task):
        demo = get_task(task).demo_task
        if demo not in step_s:
            step_s[demo], frames[demo] = _rollout(demo)
        return demo

    with tempfile.TemporaryDirectory() as tmp:
        for job in jobs:
            try:
                if job.kind == "derive":
                    estimates[job.name] = DERIVE_S
                    continue
                if job.kind not in JOB_FACTORS or not job.task:
                    continue
                demo = env_of(job.task)
                horizon = get_task(job.task).horizon
                if job.kind == "collect":
                    estimates[job.name] = _estimate("collect", job.work * step_s[demo] / max(1, job.slots), inner,
                                                    job.name)
                elif job.kind == "train":
                    config = resolved_config(job.method, policy_profile, task=demo)
                    if job.method not in train_rates:
                        data = _synthetic_dataset(Path(tmp) / f"{demo}.hdf5", demo, frames[demo],
                                                  2 * config.batch_size)
                        train_rates[job.method] = _training_rates(job.method, data, policy_profile)
                    estimates[job.name] = _estimate("train", _train_seconds(train_rates[job.method], config), inner,
                                                   job.name)
                else:  # eval, plot, video: trials of the policy in the task's environment
                    if job.method not in eval_step:  # the faster of two timings, as for every part timed
                        eval_step[job.method] = min(_eval_step_seconds(job.method, policy_profile) for _ in range(2))
                    episode = horizon * (step_s[demo] + eval_step[job.method])
                    trials = job.work / horizon if job.kind == "eval" else 1.0
                    kind = "eval_to_horizon" if job.kind == "eval" and "--no-early-stop" in job.argv else job.kind
                    estimates[job.name] = _estimate(kind, trials * episode / max(1, job.slots), inner, job.name)
            except Exception as e:  # noqa: BLE001 - a failed timing leaves that job to the first guess
                log(f"calibration: {job.name} not timed ({type(e).__name__}: {e}); its first guess stands")
    return estimates
