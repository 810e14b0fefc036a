"""Simulation speed: physics-only control steps/s, ms per camera frame, steps/s with three cameras.

Run with `phaforce-bench perf`; figures go to docs/performance.md with date, command and machine.
Goals on a 2-core CPU: physics-only >= 240 control steps/s (10x real time at f_c = 24 Hz) and
three 84x84 cameras >= 24 control steps/s (real time).

`perf --substeps [--tasks ...]`: per task, the env's physics substep rate against raw `mujoco.mj_step` on the
same model and states (the goal: a ratio >= 0.7 on every task).
"""

import time

import numpy as np


def _moving_actions(env, steps):
    """A slow circle of the TCP (2 cm radius, 1 Hz) with the gripper half open: arm in motion."""
    pos, quat = env.tcp_pose()
    t = np.arange(steps) / env.control_freq
    offsets = 0.02 * np.stack((np.cos(2 * np.pi * t) - 1, np.sin(2 * np.pi * t), np.zeros_like(t)), axis=1)
    return [np.concatenate((pos + o, quat, [0.05])) for o in offsets]


def _steps_per_second(env, steps, seed=0):
    env.reset(seed=seed)
    actions = _moving_actions(env, steps)
    env.step(actions[0])  # warm-up (first render allocates buffers)
    start = time.perf_counter()
    for a in actions[1:]:
        env.step(a)
    return (steps - 1) / (time.perf_counter() - start)


def _ms_per_frame(env, camera_mjcf_name, frames, size):
    env.sim.render(camera_name=camera_mjcf_name, width=size, height=size)
    start = time.perf_counter()
    for _ in range(frames):
        env.sim.render(camera_name=camera_mjcf_name, width=size, height=size)
    return 1000.0 * (time.perf_counter() - start) / frames


def run_perf(physics_steps=960, camera_steps=240, frames=100, size=84):
    """Measure and return a dict of named figures."""
    import robosuite

    from phaforce_bench.core.registry import load_environments

    load_environments()  # the tasks' packages register the robot and the base scene with robosuite
    results = {}
    env = robosuite.make("ContactRichEnv", robots="Rizon4s", camera_names=(), ignore_done=True)
    results["physics_only_steps_per_s"] = _steps_per_second(env, physics_steps)
    env.close()
    for quality in ("fast", "default"):
        env = robosuite.make("ContactRichEnv", robots="Rizon4s", camera_size=size, render_quality=quality, ignore_done=True)
        env.reset(seed=0)
        per_cam = {c: _ms_per_frame(env, m, frames, size) for c, m in env.CAMERA_MJCF_NAMES.items()}
        results[f"ms_per_frame_{quality}"] = float(np.mean(list(per_cam.values())))
        results[f"three_camera_steps_per_s_{quality}"] = _steps_per_second(env, camera_steps)
        env.close()
    results["camera_size"] = size
    return results


def format_perf(results):
    size = results["camera_size"]
    return "\n".join([
        "| figure | value | goal |",
        "|---|---|---|",
        f"| physics only (no cameras), control steps/s at f_c = 24 Hz | {results['physics_only_steps_per_s']:.0f} | >= 240 |",
        f"| one {size}x{size} camera frame, fast render settings | {results['ms_per_frame_fast']:.1f} ms | |",
        f"| one {size}x{size} camera frame, default render settings | {results['ms_per_frame_default']:.1f} ms | |",
        f"| three {size}x{size} cameras, control steps/s, fast settings | {results['three_camera_steps_per_s_fast']:.1f} | >= 24 |",
        f"| three {size}x{size} cameras, control steps/s, default settings | {results['three_camera_steps_per_s_default']:.1f} | |",
    ])


SUBSTEP_GOAL = 0.7  # the env's substep rate at least 70 % of raw mj_step's: the task code costs little beside physics


def _expert_actions(env, spec, steps, seed):
    """The actions of `spec`'s expert on episode `seed`, at most `steps` control steps: the arm in contact, as in
    the tasks' data and evaluations."""
    from phaforce_bench.core.rollout import rollout_expert

    return rollout_expert(env, spec, seed, record_images=False, max_steps=steps).actions


def _replay_states(env, actions, seed):
    """The MuJoCo integration state (qpos, qvel, act, ctrl, ...) at the start of each control step of the
    replayed `actions`: (T, S)."""
    import mujoco

    m, d = env.sim.model._model, env.sim.data._data
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    states = np.empty((len(actions), mujoco.mj_stateSize(m, kind)))
    env.reset(seed=seed)
    for i, a in enumerate(actions):
        mujoco.mj_getState(m, d, states[i], kind)
        env.step(a)
    return states


def _env_seconds(env, actions, seed):
    """Seconds spent in env.step over the replayed `actions` (the reset untimed)."""
    env.reset(seed=seed)
    total = 0.0
    for a in actions:
        start = time.perf_counter()
        env.step(a)
        total += time.perf_counter() - start
    return total


def _raw_seconds(model, states, n_substeps):
    """Seconds of raw mj_step: n_substeps steps from each of `states`, on a fresh MjData of the same model."""
    import mujoco

    data = mujoco.MjData(model)
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    total = 0.0
    for state in states:
        mujoco.mj_setState(model, data, state, kind)
        start = time.perf_counter()
        for _ in range(n_substeps):
            mujoco.mj_step(model, data)
        total += time.perf_counter() - start
    return total


def substep_rate(task, steps=240, repeats=5, seed=0):
    """The env's physics substep rate (substeps per second of env.step, everything a control step does
    included: n_substeps physics steps with the impedance law, the wrench, the task physics, the observation
    and evaluate()) and raw mj_step's rate on the same model from the same states, for the expert's episode
    `seed` of `task` (state mode, no cameras). Env and raw are timed alternately, `repeats` times; the medians
    of both rates and of their per-repeat ratio (robust to a loaded machine: both halves of a ratio see the
    same load)."""
    from phaforce_bench.core.registry import get_task

    spec = get_task(task)
    env = spec.make_env()
    try:
        actions = _expert_actions(env, spec, steps, seed)
        states = _replay_states(env, actions, seed)
        n = env.n_substeps * len(actions)
        env_rates, raw_rates = [], []
        for _ in range(repeats):
            env_rates.append(n / _env_seconds(env, actions, seed))
            raw_rates.append(n / _raw_seconds(env.sim.model._model, states, env.n_substeps))
    finally:
        env.close()
    ratios = np.array(env_rates) / np.array(raw_rates)
    return {"control_steps": len(actions), "repeats": repeats, "env_substeps_per_s": float(np.median(env_rates)),
            "raw_mj_step_per_s": float(np.median(raw_rates)), "ratio": float(np.median(ratios)),
            "ratio_min": float(ratios.min()), "ratio_max": float(ratios.max())}


def run_substep_rates(tasks=None, steps=240, repeats=5, seed=0, log=print):
    from phaforce_bench.core.registry import task_names

    results = {}
    for task in tasks or task_names():
        results[task] = substep_rate(task, steps, repeats, seed)
        log(f"{task}: ratio {results[task]['ratio']:.2f}")
    return results


def format_substep_rates(results):
    rows = ["| task | control steps | env substeps/s | raw mj_step/s | ratio (median [min, max]) | goal |",
            "|---|---|---|---|---|---|"]
    for task, r in results.items():
        rows.append(f"| {task} | {r['control_steps']} x {r['repeats']} | {r['env_substeps_per_s']:.0f} "
                    f"| {r['raw_mj_step_per_s']:.0f} | {r['ratio']:.2f} [{r['ratio_min']:.2f}, {r['ratio_max']:.2f}] "
                    f"| >= {SUBSTEP_GOAL} |")
    return "\n".join(rows)


PERF_TASK = "usb"  # the task a timed network is built for (its K phases; the timings hardly depend on it)


def _untrained(method, profile, obs_mode, optimize, rng, device="cpu"):
    """An untrained `method` network built with `profile` (obs_mode overridden) for PERF_TASK on `device`, and
    random observations of n_obs frames for it."""
    from phaforce_bench.lib.constants import proprio_dim
    from phaforce_bench.core.policy import apply_profile
    from phaforce_bench.core.registry import get_task, method_class

    cls = method_class(method)
    config = apply_profile(cls.config_class(), profile)
    if obs_mode:
        config = type(config).from_dict({**config.to_dict(), "obs_mode": obs_mode})
    shapes = {"wrench_hist": (config.wrench_window, 6), "proprio": (proprio_dim(config.gripper_obs),)}
    if config.obs_mode == "image":
        shapes.update({f"{c}_image": (84, 84, 3) for c in config.cameras})
    else:
        shapes["object_state"] = (10,)
    policy = cls(config, shapes, get_task(PERF_TASK)).to(device).eval().optimize_for_inference(optimize)
    n = config.n_obs_steps
    obs = {k: (rng.integers(0, 255, (n,) + s).astype(np.uint8) if k.endswith("_image")
               else rng.normal(size=(n,) + s).astype(np.float32)) for k, s in shapes.items()}
    return policy, obs


def _median_ms(call, calls, warmup=3, device="cpu"):
    """Median ms of `call()` (the first `warmup` calls trace and are not timed). The median, not the mean: on
    a shared 2-core VM a few calls are slowed by the neighbours. On a GPU each call is waited for (its kernels
    run asynchronously)."""
    import torch

    sync = torch.cuda.synchronize if torch.device(device).type == "cuda" else (lambda: None)
    times = []
    with torch.inference_mode():
        for _ in range(warmup):
            call()
        sync()
        for _ in range(calls):
            start = time.perf_counter()
            call()
            sync()
            times.append(time.perf_counter() - start)
    return 1000.0 * float(np.median(times))


def plan_latency(method="dp", profile="cpu", obs_mode=None, calls=20, threads=None, optimize=True, device="cpu"):
    """Median ms per Slow planning call (10 DDIM steps, batch 1) of an untrained `method` network
    built with `profile` on `device`; optimize: the inference fast path that load_policy turns on."""
    import torch

    if threads:
        torch.set_num_threads(threads)
    policy, obs = _untrained(method, profile, obs_mode, optimize, np.random.default_rng(0), device)
    return _median_ms(lambda: policy.plan(obs), calls, device=device)


def corrector_latency(method="phaforce", profile="cpu", obs_mode=None, calls=200, threads=None, device="cpu"):
    """Median ms per f_c call of a method's corrector, batch 1, fast path on: {"correct_ms"} for the whole
    correct() step, plus PhaForce's parts ("cap_ms" CAP alone, "fast_ms" Fast alone on CAP's outputs).

    correct() is timed at the last step of a freshly planned chunk: the dearest step for a decoder that
    re-decodes from the chunk's start (RDP runs its GRU over all H_a wrench samples there)."""
    import torch

    from phaforce_bench.core.policy.base import Chunk
    from phaforce_bench.core.policy.tensors import obs_tensors

    if threads:
        torch.set_num_threads(threads)
    policy, obs = _untrained(method, profile, obs_mode, True, np.random.default_rng(0), device)
    if not policy.has_corrector:
        raise ValueError(f"{method!r} has no corrector (Policy.has_corrector): nothing to time at f_c")
    one = {k: v[-1:] for k, v in obs.items()}
    slow = np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0, 0.05])
    with torch.inference_mode():
        chunk = Chunk.of(policy.plan(obs))
    probes = {}
    if hasattr(policy, "contact_and_phase"):  # PhaForce: CAP and Fast apart
        current = obs_tensors(one, policy.device)  # what correct() makes of `one`
        visual, wrench, proprio = policy._frames(current)
        contact, belief = policy.contact_and_phase(visual, wrench, proprio)
        history = torch.zeros(1, policy.config.action_history, 10, device=policy.device)
        probes["cap_ms"] = lambda: policy.contact_and_phase(visual, wrench, proprio)
        probes["fast_ms"] = lambda: policy.channel_residual(wrench, proprio, current["proprio"][:, 0], history,
                                                            contact, belief)
    probes["correct_ms"] = lambda: policy.correct(one, slow, len(chunk) - 1, chunk)
    return {name: _median_ms(call, calls, device=device) for name, call in probes.items()}


CORRECTOR_CONFIGS = (("cpu", "state"), ("paper", "state"), ("cpu", "image"), ("paper", "image"))
CORRECTOR_COLUMNS = (("cap_ms", "CAP"), ("fast_ms", "Fast"), ("correct_ms", "correct(), the whole f_c step"))


def run_corrector_latency(methods=("phaforce",), threads=None, log=print):
    results = {}
    for method in methods:
        for profile, mode in CORRECTOR_CONFIGS:
            for name, ms in corrector_latency(method, profile, mode, calls=50 if mode == "image" else 300,
                                              threads=threads).items():
                results[f"{method}_{profile}_{mode}_{name}"] = ms
                log(f"{method}_{profile}_{mode}_{name}: {ms:.2f}")
    return results


def _latency_table(results, methods, configs, columns, digits):
    """Markdown rows of {method}_{profile}_{mode}_{suffix} ms figures; columns: (suffix, header) pairs ("-" where a
    method has no such figure)."""
    rows = ["| network | obs | " + " | ".join(h for _, h in columns) + " |", "|---|---|" + "---|" * len(columns)]
    for method in methods:
        for profile, mode in configs:
            key = f"{method}_{profile}_{mode}"
            if any(f"{key}_{suffix}" in results for suffix, _ in columns):
                cells = " | ".join(f"{results[f'{key}_{suffix}']:.{digits}f} ms" if f"{key}_{suffix}" in results
                                   else "-" for suffix, _ in columns)
                rows.append(f"| {method}, `{profile}` profile | {mode} | {cells} |")
    return "\n".join(rows)


def format_corrector_latency(results, methods=("phaforce",)):
    return _latency_table(results, methods, CORRECTOR_CONFIGS, CORRECTOR_COLUMNS, 2)


PLAN_CONFIGS = (("cpu", "state"), ("cpu", "image"), ("paper", "state"), ("paper", "image"))


def run_plan_latency(methods=("dp", "dp_force"), threads=None, log=print):
    """{method}_{profile}_{mode}_plan_ms for the fast path and _eager_plan_ms for the eager network."""
    results = {}
    for method in methods:
        for profile, mode in PLAN_CONFIGS:
            calls = 10 if profile == "paper" else 50
            for suffix, optimize in (("plan_ms", True), ("eager_plan_ms", False)):
                key = f"{method}_{profile}_{mode}_{suffix}"
                results[key] = plan_latency(method, profile, mode, calls=calls, threads=threads, optimize=optimize)
                log(f"{key}: {results[key]:.1f}")
    return results


def format_plan_latency(results, methods=("dp", "dp_force")):
    return _latency_table(results, methods, PLAN_CONFIGS, (("plan_ms", "planning call (fast path)"),
                          ("eager_plan_ms", "eager network")), 1)


# (profile, obs mode, training steps timed): image steps are ~100x dearer than state steps on a CPU.
TRAIN_CONFIGS = (("cpu", "state", 200), ("cpu", "image", 6), ("paper", "image", 4))
# The config field that sets each training stage's step count (TrainStage names of every method): a timing run
# trains each stage the same number of steps and reports each stage's rate on its own.
STAGE_STEP_FIELDS = {"main": "train_steps", "slow": "train_steps", "latent": "train_steps",
                     "cap": "cap_train_steps", "fast": "fast_train_steps", "tokenizer": "tokenizer_train_steps"}


def train_throughput(method, data, profile, obs_mode, steps, device="cpu"):
    """Training samples/s of `method` with `profile` (obs_mode overridden) on the dataset `data` on `device`,
    through the real training loop (phaforce_bench.app.train.train_method) in a scratch folder, every stage
    `steps` steps; the dataset load is timed apart. Returns stages {name: samples/s}, samples_per_s (the stages'
    rates combined in the profile's own numbers of steps per stage: what a full training of the profile runs at),
    train_wall_s, setup_s and steps."""
    import tempfile

    from phaforce_bench.app.train import resolved_config, train_method
    from phaforce_bench.core.dataset import read_metadata

    config = resolved_config(method, profile, task=read_metadata(data)["task"])  # the task's own steps (wiping: 12000)
    overrides = {"obs_mode": obs_mode, "checkpoint_every": steps, "warmup_steps": 1,
                 **{f: steps for f in set(STAGE_STEP_FIELDS.values()) if hasattr(config, f)}}
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        _, summary = train_method(method, data, tmp, profile=profile, progress=False, log=lambda *a, **k: None,
                                  overrides=overrides, device=device)
        total = time.perf_counter() - start
    rates = {name: s["samples_per_s"] for name, s in summary["stages"].items()}
    wall = sum(s["wall_time_s"] for s in summary["stages"].values())
    # the whole method's rate in the profile's mix of stages (PhaForce `cpu`: 1500 CAP, 6000 Slow, 1500 Fast steps)
    profile_steps = {name: getattr(config, STAGE_STEP_FIELDS[name]) for name in rates}
    mixed = sum(profile_steps.values()) / sum(n / rates[name] for name, n in profile_steps.items())
    return {"samples_per_s": mixed, "train_wall_s": wall, "setup_s": total - wall, "steps": steps, "stages": rates}


def run_train_throughput(state_data, image_data=None, methods=("dp", "dp_force"), log=print, steps=None):
    """train_throughput of every method in every TRAIN_CONFIGS row (the image rows only with image_data);
    steps: every row timed over this many steps instead of its own."""
    results = {}
    for method in methods:
        for profile, mode, row_steps in TRAIN_CONFIGS:
            steps_timed = steps or row_steps
            if mode == "image" and image_data is None:
                continue
            key = f"{method}_{profile}_{mode}"
            data = state_data if mode == "state" else image_data
            results[key] = train_throughput(method, data, profile, mode, steps_timed)
            log(f"{key}: {results[key]['samples_per_s']:.1f} samples/s ({steps_timed} steps)")
    return results


def format_train_throughput(results):
    rows = ["| network | obs | samples/s (the profile's stage mix) | per stage | steps timed per stage | dataset load |",
            "|---|---|---|---|---|---|"]
    for key, r in results.items():
        method, profile, mode = key.rsplit("_", 2)
        stages = r.get("stages", {})
        per_stage = ", ".join(f"{name} {rate:.0f}" for name, rate in stages.items()) if len(stages) > 1 else ""
        rows.append(f"| {method}, `{profile}` profile | {mode} | {r['samples_per_s']:.1f} | {per_stage} | {r['steps']} "
                    f"| {r['setup_s']:.0f} s |")
    return "\n".join(rows)


# ---------------------------------------------------------------- `phaforce-bench perf`
def add_arguments(p):
    from phaforce_bench.app.options import COUNT, int_at_least

    p.add_argument("--physics-steps", type=COUNT, default=960)
    p.add_argument("--camera-steps", type=COUNT, default=240)
    p.add_argument("--size", type=int_at_least(8), default=84, help="camera image size in pixels")
    p.add_argument("--out", help="also write the figures as JSON here")
    p.add_argument("--plan", action="store_true", help="time Slow planning calls (10 DDIM steps) instead")
    p.add_argument("--train", action="store_true", help="time training (samples/s) in state and image mode instead")
    p.add_argument("--corrector", action="store_true",
                   help="time the f_c corrector calls (PhaForce's CAP and Fast, RDP's decoder) instead")
    p.add_argument("--substeps", action="store_true",
                   help="per task, the env's physics substep rate against raw mj_step on the same model and states "
                        "instead")
    p.add_argument("--tasks", nargs="*", help="--substeps: the tasks timed (default: every registered task)")
    p.add_argument("--task-steps", type=COUNT, default=240,
                   help="--substeps: control steps of the expert's episode replayed per task")
    p.add_argument("--repeats", type=COUNT, default=5, help="--substeps: timed replays per task (medians)")
    p.add_argument("--methods", nargs="*",
                   help="--plan / --corrector / --train: the methods timed (default dp dp_force / phaforce / dp dp_force)")
    p.add_argument("--state-data", help="--train: a state-mode dataset")
    p.add_argument("--image-data", help="--train: an image-mode dataset of the same task (without it, state mode only)")
    p.add_argument("--threads", type=COUNT, help="torch threads for --plan / --train")


def main(args):
    from phaforce_bench.app.options import command_record, print_record
    from phaforce_bench.lib.io import check_writable

    if args.out:
        check_writable(args.out, "--out")
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    if args.plan:
        methods = tuple(args.methods or ("dp", "dp_force"))
        record = command_record(run_plan_latency(methods))  # threads set above
        table = format_plan_latency(record["results"], methods)
    elif args.corrector:
        methods = tuple(args.methods or ("phaforce",))
        record = command_record(run_corrector_latency(methods))
        table = format_corrector_latency(record["results"], methods)
    elif args.substeps:
        import sys

        from phaforce_bench.core.registry import get_task

        for name in args.tasks or ():
            get_task(name)  # an unknown name fails here, listing the known ones, before any timing
        record = command_record(run_substep_rates(args.tasks, args.task_steps, args.repeats,
                                                  log=lambda m: print(m, file=sys.stderr)))
        table = format_substep_rates(record["results"])
    elif args.train:
        if not args.state_data:
            raise SystemExit("perf --train needs --state-data (and for the image rows --image-data): datasets from "
                             "phaforce-bench collect")
        methods = tuple(args.methods or ("dp", "dp_force"))
        record = command_record(run_train_throughput(args.state_data, args.image_data, methods))
        table = format_train_throughput(record["results"])
    else:
        record = command_record(run_perf(physics_steps=args.physics_steps, camera_steps=args.camera_steps,
                                         size=args.size))
        table = format_perf(record["results"])
    print_record(record, table, args.out)
