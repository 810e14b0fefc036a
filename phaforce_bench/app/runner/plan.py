"""What `phaforce-bench run` does, as a list of jobs: collect -> train (or derive) -> evaluate.

A run profile names the policy training profile, the tasks and methods, the ablation variants and the tasks
they are evaluated on (the paper's: usb and Wipe-OOD, and Wipe-ID for the wiping table's w/o Fast row), the
number of demonstrations and trials and the seeds. `plan_jobs` turns it into jobs with their dependencies;
each job is one `phaforce-bench` command whose output proves it done, so a rerun of the same command skips
what is finished and the commands themselves resume what was interrupted (collect's shards, train's
train_state.pt, eval's per-trial progress).

Results folder layout (out/):
    data/<task>.hdf5                       demonstrations (collect)
    runs/<method>_<demo task>/policy.pt    trained policies (train, or derive for a variant built from another run)
    eval/eval_<method>_<task>.jsonl        per-trial records, and .summary.json (eval)
    videos/<method>_<task>.mp4             the first trial of each evaluation, rendered (run --video)
    tables/, plots/, logs/, run.json       written by the runner (phaforce_bench.app.runner.report)

A job is keyed by what it computes (its command line: method, profile, task, seeds, counts) and, for training,
by the resolved config recorded in the run folder's config.json: a folder holding a run of another config is
refused, not overwritten. The code version is recorded, not keyed: keying on it would redo a days-long study
after every commit, documentation ones included; records carry it, and `leaderboard` refuses to merge results
whose task or executor versions differ.
"""

import inspect
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from phaforce_bench.core.executor import ExecutorConfig
from phaforce_bench.core.registry import get_task, method_class
from phaforce_bench.reporting.summary import summary_path

ALL_TASKS = ("charger", "usb", "drawer", "wipe-id", "wipe-ood")
# What a run profile trains by default, the run's choice: the tables' rows come from each Policy's declarations.
MAIN_METHODS = ("dp", "dp_force", "rdp", "phaforce")
# The paper's ablation table is on usb and Wipe-OOD; its wiping tables also list w/o Fast on both wiping tasks.
ABLATIONS = {"phaforce_wo_pb": ("usb", "wipe-ood"), "phaforce_wo_ori": ("usb", "wipe-ood"),
             "phaforce_wo_fast": ("usb", "wipe-id", "wipe-ood")}

EPISODE_FIGURE_METHODS = ("phaforce",)  # `phaforce-bench plot` needs a contact-aware phase predictor


@dataclass(frozen=True)
class RunProfile:
    """One named study. tasks x methods are all evaluated; each ablation on its own tasks (within `tasks`)."""

    name: str
    policy_profile: str  # the training profile (phaforce_bench.core.policy.PROFILES)
    tasks: tuple = ALL_TASKS
    methods: tuple = MAIN_METHODS
    ablations: dict = field(default_factory=lambda: dict(ABLATIONS))
    demos: int = 80  # per demonstration task (the paper's 80)
    trials: int = 20  # per (method, task) (the paper's 20)
    demo_seed: int = 0  # demonstration i uses demo_seed + i
    eval_seed: int = 1000  # trial i uses eval_seed + i: disjoint from the demonstrations' seeds
    workers: int = 2  # jobs at a time, one torch thread each
    obs_mode: str = "state"
    description: str = ""
    # Training seeds per method (1 if not named): seed k of a method is trained with `train --seed k`, its data and
    # trial seeds shared; a derived variant (w/o Fast) has its source's. The tables pool a cell's seeds.
    train_seeds: dict = field(default_factory=dict)
    # Where trainings run (train --device): "cpu", or "auto" (a GPU where the job's machine has one, else the CPU).
    train_device: str = "cpu"
    # Sweeps the profile runs with its evaluations, as `--sweep` takes them ("PARAM=V1,V2,..."): part of the study,
    # so its committed folder is what `run --profile <name>` makes (a --sweep of the same parameter replaces one).
    sweeps: tuple = ()

    def seeds_of(self, method):
        """How many training seeds `method` gets (a derived variant: its source's)."""
        source = getattr(method_class(method), "derived_from", None)
        return self.train_seeds.get(source or method, 1)


RUN_PROFILES = {
    # The newcomer's first run (<= 20 min on 2 cores): charger demonstrations -> DP and PhaForce (the quick training
    # profile) -> 20 charger trials. PhaForce w/o Fast costs no training (PhaForce's own networks without the
    # corrector) and isolates what the force corrector does. Not wiping: within this budget no policy reaches the
    # wiping phase of Wipe-ID (see docs/running_a_study.md); `--tasks wipe-id wipe-ood` runs it anyway.
    # Its sweeps: the socket misperceived by 0, 3 and 6 mm (what the force corrector recovers) and protocol v3's
    # early stop against the count at the horizon.
    "quick": RunProfile("quick", "quick", tasks=("charger",), methods=("dp", "phaforce"),
                        ablations={"phaforce_wo_fast": ("charger", "usb", "wipe-id", "wipe-ood")},
                        description="charger demos -> DP vs PhaForce (and PhaForce w/o Fast) on charger",
                        sweeps=("socket_offset=0,0.003,0.006", "early_stop=1,0")),
    # The whole study in state mode with the `cpu` training profile's recipe (hours on a 2-core machine; resumable).
    # DP and PhaForce get 3 training seeds (Diffusion Policy's and robomimic's count), the other methods one.
    "cpu": RunProfile("cpu", "cpu", description="every task, method and ablation, state observations",
                      train_seeds={"dp": 3, "phaforce": 3}),
    # Full fidelity: three 84x84 views, the paper's network sizes and schedules; for a GPU.
    "paper": RunProfile("paper", "paper", workers=1, obs_mode="image", train_device="auto",
                        description="the paper's configuration"),
}


@dataclass
class Job:
    """One phaforce-bench command of the run. `done` is the file whose existence proves it finished."""

    kind: str  # collect | train | derive | eval | plot
    name: str  # e.g. "train phaforce on usb"
    argv: list  # the command's arguments after `phaforce-bench` (derive: a python -m module)
    done: Path
    needs: tuple = ()  # names of the jobs it waits for
    task: str = ""
    method: str = ""
    slots: int = 1  # worker slots it takes: its own processes (collect spawns one episode worker per slot)
    gpus: float = 0.0  # GPUs it asks a Ray cluster for (a training on a GPU profile); the local backend shares one
    # How much it does, in its kind's unit, for the ETA: a training the samples of its main stage (steps x batch),
    # an evaluation or collection its episodes x the task's horizon; 1 for the rest. A 12000-step wiping training
    # is then estimated at twice a 6000-step one from the same machine's seconds per sample.
    work: float = 1.0


def resolve_profile(name, tasks=None, methods=None, trials=None, workers=None, train_seeds=None):
    """The run profile `name` with the command line's narrowing (--tasks, --methods) and counts applied
    (train_seeds: that many training seeds for every method)."""
    if name not in RUN_PROFILES:
        raise ValueError(f"--profile {name!r}: expected one of {sorted(RUN_PROFILES)}")
    profile = RUN_PROFILES[name]
    for t in tasks or ():
        get_task(t)  # an unknown name lists the valid ones
    for m in methods or ():
        method_class(m)
    changes = {}
    if tasks:
        changes["tasks"] = tuple(tasks)
    if methods:  # named methods: the main ones among them everywhere, the ablations among them on their tasks
        changes["methods"] = tuple(m for m in methods if m not in ABLATIONS)
        changes["ablations"] = {m: ts for m, ts in ABLATIONS.items() if m in methods}
    if trials is not None:
        changes["trials"] = trials
    if workers is not None:
        changes["workers"] = workers
    narrowed = replace(profile, **changes)
    if train_seeds is not None:
        trained = {getattr(method_class(m), "derived_from", None) or m for m, _ in evaluations(narrowed)}
        narrowed = replace(narrowed, train_seeds={m: train_seeds for m in sorted(trained)})
    return narrowed


def evaluations(profile):
    """(method, task) pairs the profile evaluates, main methods first, in task order."""
    pairs = [(m, t) for m in profile.methods for t in profile.tasks]
    pairs += [(m, t) for m, ts in profile.ablations.items() for t in profile.tasks if t in ts]
    return pairs


def plan_jobs(profile, out):
    """The jobs of a run into `out`, in an order that respects their dependencies."""
    out = Path(out)
    jobs, seen = [], set()

    def add(job):
        if job.name not in seen:
            seen.add(job.name)
            jobs.append(job)
        return job.name

    for method, task in evaluations(profile):
        demo = get_task(task).demo_task
        data = out / "data" / f"{demo}.hdf5"
        # Collecting takes every slot with that many episode workers: the first job of a run has the machine to
        # itself, and a dataset does not depend on how many workers collected it (episode i has seed S + i).
        collect = add(Job("collect", f"collect {demo}", ["collect", "--task", demo, "--episodes", str(profile.demos),
                                                          "--obs", profile.obs_mode, "--seed", str(profile.demo_seed),
                                                          "--workers", str(profile.workers), "--out", str(data)],
                          done=data.with_name(f"{data.name}.done"), task=demo, slots=profile.workers,
                          work=float(profile.demos * get_task(demo).horizon)))
        for k in range(profile.seeds_of(method)):
            fit = _fit_jobs(add, profile, out, method, demo, data, collect, k)
            add(_eval_job("eval", _named(f"eval {method} on {task}", k), out, method, task, profile.trials,
                          profile.eval_seed, out / "eval" / f"eval_{method}_{task}{_suffix(k)}.jsonl", "--resume",
                          seed_index=k))
            if method in EPISODE_FIGURE_METHODS and k == 0:  # the contact / phase / F_z figure, the first trial's seed
                # Its proof is the figure itself (written, then renamed), which the results folder keeps: a study
                # continued with --keep-evaluations on a machine without the checkpoints does not retrain for it.
                figure = out / "plots" / f"episode_{method}_{task}.png"
                add(Job("plot", f"plot {method} on {task}", ["plot", "--checkpoint", str(_run_dir(out, method, demo)
                                                                                       / "policy.pt"),
                                                             "--task", task, "--seed", str(profile.eval_seed), "--out",
                                                             str(figure)],
                        done=figure, needs=(fit,), task=task, method=method))
    # Every collection first: each takes all the slots, so none waits behind trainings that hold one.
    return [j for j in jobs if j.kind == "collect"] + [j for j in jobs if j.kind != "collect"]


# Which of several ready jobs comes first in evaluations_first: collections (each takes every slot), then what
# waits on a finished training (its evaluations, plots, derivations), then the next training.
_RANK = {"collect": 0, "train": 2}


def evaluations_first(jobs):
    """`jobs` (in dependency order) reordered so that every job comes as soon as its needs allow, a training's
    evaluations before the next training: the scheduler starts the first ready job of the list, so a policy is
    evaluated (its sweeps included) as soon as it is trained, and a study stopped part way keeps whole cells, whose
    records a machine without the checkpoints continues from (run --keep-evaluations) instead of training again."""
    import heapq

    index = {job.name: i for i, job in enumerate(jobs)}
    waiting = {job.name: len(job.needs) for job in jobs}
    after = {job.name: [] for job in jobs}
    for job in jobs:
        for need in job.needs:
            after[need].append(job)
    ready = [(_RANK.get(job.kind, 1), index[job.name], job) for job in jobs if not job.needs]
    heapq.heapify(ready)
    ordered = []
    while ready:
        job = heapq.heappop(ready)[2]
        ordered.append(job)
        for other in after[job.name]:
            waiting[other.name] -= 1
            if not waiting[other.name]:
                heapq.heappush(ready, (_RANK.get(other.kind, 1), index[other.name], other))
    if len(ordered) != len(jobs):
        raise ValueError(f"the plan's needs form a cycle among {sorted(n for n, w in waiting.items() if w)}")
    return ordered


def _suffix(k):
    """Training seed k's suffix in file and folder names: none for seed 0 (a one-seed study's names), _seed<k>."""
    return f"_seed{k}" if k else ""


def _named(name, k):
    return f"{name} seed {k}" if k else name


def _run_dir(out, method, demo, k=0):
    return Path(out) / "runs" / f"{method}_{demo}{_suffix(k)}"


def _fit_jobs(add, profile, out, method, demo, data, collect, k):
    """Add the job that makes training seed k of `method`'s policy for `demo` (a training, or a derivation from the
    source's seed k, whose training is added too); returns its name."""
    run = _run_dir(out, method, demo, k)
    source = getattr(method_class(method), "derived_from", None)
    if source:  # built from another method's finished run (e.g. PhaForce w/o Fast from PhaForce)
        source_run = _run_dir(out, source, demo, k)
        src = add(_train_job(profile, _fit_job_name(source, demo, k), _train_argv(source, demo, data, profile,
                                                                                   source_run, k),
                             source_run, (collect,), demo, source))
        return add(Job("derive", _fit_job_name(method, demo, k),
                       ["-m", "phaforce_bench.app.runner.derive", method, str(source_run), str(run)],
                       done=run / "done", needs=(src,), task=demo, method=method))
    return add(_train_job(profile, _fit_job_name(method, demo, k), _train_argv(method, demo, data, profile, run, k),
                          run, (collect,), demo, method))


# Sweepable settings of the executor and the protocol -> (their eval options at a value, the largest value, the
# evaluation's own setting). The early_stop sweep evaluates the same policies under protocol v3 (1) and to the
# horizon (0, the count before v3).
EXECUTOR_SWEEPS = {"latency_steps": (lambda v: ["--latency", str(v)], None, ExecutorConfig().latency_steps),
                   "early_stop": (lambda v: [] if v else ["--no-early-stop"], 1, 1)}
# TaskSpec fields a shifted copy of a task (train_task set) may change beside its environment's settings; any other
# difference (horizon, phases, metrics, ...) makes its evaluation another experiment than the sweep point's.
_COPY_FIELDS = ("name", "env", "env_kwargs", "gym_id", "description", "train_task", "validity_checks")


def parse_sweep(text):
    """"board_raise=0,0.01,0.02" -> ("board_raise", (0.0, 0.01, 0.02)); a clear error otherwise."""
    name, sep, values = text.partition("=")
    try:
        parsed = tuple(float(v) for v in values.split(",")) if sep and name else ()
    except ValueError:
        parsed = ()
    if not parsed:
        raise ValueError(f"--sweep {text!r}: expected PARAM=V1,V2,... with numbers (e.g. board_raise=0,0.01,0.02)")
    if not all(math.isfinite(v) for v in parsed):
        raise ValueError(f"--sweep {text!r}: every value must be a finite number")
    if name in EXECUTOR_SWEEPS:
        top = EXECUTOR_SWEEPS[name][1]
        if any(v != int(v) or v < 0 or (top is not None and v > top) for v in parsed):
            raise ValueError(f"--sweep {text!r}: {name} takes whole numbers >= 0"
                             + (f" and <= {top}" if top is not None else " (control steps)"))
        parsed = tuple(int(v) for v in parsed)
    if len(set(parsed)) != len(parsed):  # two jobs of one name would write one file (the runner keys jobs by name)
        raise ValueError(f"--sweep {text!r}: a value is given twice")
    return name, parsed


def run_sweeps(profile, extra=(), profile_sweeps=True):
    """[(param, values)] a run sweeps: the profile's own (RunProfile.sweeps; those no task of a narrowed run takes
    are left out), unless profile_sweeps is False, then `extra` (--sweep texts), which replace the profile's
    sweep of the same parameter. parse_sweep's errors for a bad text."""
    sweeps = {}
    for text in profile.sweeps if profile_sweeps else ():
        param, values = parse_sweep(text)
        if param in EXECUTOR_SWEEPS or any(param in get_task(t).env_parameters() and not get_task(t).train_task
                                           for t in profile.tasks):
            sweeps[param] = values
    for text in extra:
        param, values = parse_sweep(text)
        sweeps[param] = values
    return list(sweeps.items())


def check_sweep_values(profile, param, values):
    """Each value within the declared type and range of `param` on every task the sweep runs on (ValueError naming
    --sweep, else the first eval job would refuse it only when it starts); executor settings are checked by
    parse_sweep."""
    if param in EXECUTOR_SWEEPS:
        return
    for task in sweep_tasks(profile, param):
        declared = get_task(task).env_parameter(param)
        if declared.size:
            raise ValueError(f"--sweep {param}: a {declared.describe()}, not a number to sweep")
        for value in values:
            try:
                declared.parse(value)
            except ValueError as e:
                raise ValueError(f"--sweep on {task}: {e}") from None


def sweep_tasks(profile, param):
    """The profile's tasks a sweep of `param` runs on: every task for an executor setting, else each task whose
    environment takes the parameter, except a shifted copy of another (a task with train_task set, e.g.
    Wipe-OOD: the board_raise sweep on Wipe-ID passes through its point)."""
    if param in EXECUTOR_SWEEPS:
        return list(profile.tasks)
    tasks = [t for t in profile.tasks if param in get_task(t).env_parameters() and not get_task(t).train_task]
    if not tasks:
        raise ValueError(f"--sweep {param}: no task of the run takes it (tasks {list(profile.tasks)}); executor "
                         f"settings: {sorted(EXECUTOR_SWEEPS)}, or a parameter of a task's environment "
                         f"(`phaforce-bench tasks` names the environments)")
    return tasks


def _env_settings(spec):
    """{parameter: value} of the environment a task evaluates in: its env_kwargs, else each declared parameter's
    keyword default in the environment class (the first __init__ along the MRO that names it)."""
    settings = {}
    for name in spec.env_parameters():
        if name in spec.env_kwargs:
            settings[name] = spec.env_kwargs[name]
            continue
        for cls in spec.env_class.__mro__:
            keyword = inspect.signature(cls.__init__).parameters.get(name) if "__init__" in vars(cls) else None
            if keyword is not None:
                settings[name] = keyword.default
                break
    return settings


def _same_setting(a, b):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=0.0, abs_tol=1e-12)
    return a == b


def sweep_point_source(profile, task, param, value):
    """The task of the run whose own evaluation is the sweep point (task, param=value) itself, or None.

    The point is the task's own evaluation where `value` is the evaluation's own setting (an executor setting's
    default, or the task's environment's); or a shifted copy's (a task of the run with train_task = task, e.g.
    Wipe-OOD) whose environment class is the task's or a subclass, whose environment settings equal the task's
    but for param = value, and whose declaration differs from the task's in nothing else (_COPY_FIELDS). Its trials
    are then the point's trials, seed for seed: the same environment, settings and seeds, so evaluating the point
    again would repeat those records trial for trial (see docs/running_a_study.md)."""
    if param in EXECUTOR_SWEEPS:
        return task if value == EXECUTOR_SWEEPS[param][2] else None
    spec = get_task(task)
    settings = _env_settings(spec)
    if _same_setting(settings.get(param), value):
        return task
    for other in profile.tasks:
        copy = get_task(other)
        if copy.train_task != task or not issubclass(copy.env_class, spec.env_class):
            continue
        theirs = _env_settings(copy)
        if (set(theirs) == set(settings) and _same_setting(theirs[param], value)
                and all(_same_setting(theirs[k], settings[k]) for k in settings if k != param)
                and all(getattr(copy, f.name) == getattr(spec, f.name) for f in fields(spec)
                        if f.name not in _COPY_FIELDS)):
            return other
    return None


def sweep_aliases(profile, param, values):
    """{value: {task: (source task, methods)}}: the sweep's points that are evaluations of the run itself
    (sweep_point_source), for the methods the run evaluates on both; sweep_jobs runs no job for them, and the
    report reads them from out/eval (report.record_sweep_aliases)."""
    planned = set(evaluations(profile))
    aliases = {}
    for task in sweep_tasks(profile, param):
        for value in values:
            source = sweep_point_source(profile, task, param, value)
            methods = sorted(m for m, t in planned if t == task and (m, source) in planned) if source else []
            if methods:
                aliases.setdefault(value, {})[task] = (source, methods)
    return aliases


def sweep_jobs(profile, out, param, values):
    """Eval jobs of every (method, task) of the run at each value of `param`, on each of the run's trained policies
    (every training seed, as the main table: a curve of one seed carries that seed's variance):
    out/sweeps/<param>=<value>/eval_<method>_<task>[_seed<k>].jsonl. A point that is one of the run's own
    evaluations (sweep_aliases) gets no job."""
    check_sweep_values(profile, param, values)
    jobs, tasks, aliases = [], sweep_tasks(profile, param), sweep_aliases(profile, param, values)
    for method, task in evaluations(profile):
        if task not in tasks:
            continue
        for value in values:
            if method in aliases.get(value, {}).get(task, (None, ()))[1]:
                continue
            option = EXECUTOR_SWEEPS[param][0](value) if param in EXECUTOR_SWEEPS else ["--env", f"{param}={value:g}"]
            folder = Path(out) / "sweeps" / f"{param}={value:g}"
            for k in range(profile.seeds_of(method)):
                jobs.append(_eval_job("eval", _named(f"eval {method} on {task} at {param}={value:g}", k), out, method,
                                      task, profile.trials, profile.eval_seed,
                                      folder / f"eval_{method}_{task}{_suffix(k)}.jsonl", "--resume", *option,
                                      seed_index=k))
    return jobs


def video_jobs(profile, out):
    """One job per (method, task) evaluation of the run: its first trial again (the same seed, so the same
    episode: rendering changes no physics), recorded as out/videos/<method>_<task>.mp4 from the three cameras with
    the labelled and believed phase and F_n drawn under them; the trial's own record beside it."""
    videos = Path(out) / "videos"
    return [_eval_job("video", f"video {method} on {task}", out, method, task, 1, profile.eval_seed,
                      videos / f"eval_{method}_{task}.jsonl", "--video", str(videos / f"{method}_{task}.mp4"))
            for method, task in evaluations(profile)]


def _eval_job(kind, name, out, method, task, trials, seed, jsonl, *options, seed_index=0):
    """A `phaforce-bench eval` job of the run's policy for (method, task) (training seed `seed_index`) into `jsonl`;
    done once its summary exists; it waits for the job that makes the policy."""
    spec = get_task(task)
    demo, jsonl = spec.demo_task, Path(jsonl)
    return Job(kind, name, ["eval", "--checkpoint", str(_run_dir(out, method, demo, seed_index) / "policy.pt"),
                            "--task", task, "--trials", str(trials), "--seed", str(seed), "--out", str(jsonl),
                            *options],
               done=summary_path(jsonl),
               needs=(_fit_job_name(method, demo, seed_index),), task=task, method=method,
               work=float(trials * spec.horizon))


def _fit_job_name(method, demo_task, k=0):
    """The job that makes `method`'s policy for `demo_task` (training seed k): its training run, or its derivation
    (derived_from)."""
    verb = "derive" if getattr(method_class(method), "derived_from", None) else "train"
    return _named(f"{verb} {method} on {demo_task}", k)


def _train_argv(method, task, data, profile, run, k=0):
    return (["train", "--method", method, "--task", task, "--data", str(data), "--profile", profile.policy_profile,
             "--obs", profile.obs_mode, "--out", str(run), "--resume-if-present"] + (["--seed", str(k)] if k else [])
            + (["--device", profile.train_device] if profile.train_device != "cpu" else []))


def _train_job(profile, name, argv, run, needs, task, method):
    """A training job; on a profile that trains on a GPU it asks for one (the Ray backend's num_gpus)."""
    from phaforce_bench.core.policy import apply_profile

    config = apply_profile(method_class(method).config_class(), profile.policy_profile, task)
    return Job("train", name, argv, done=run / "done", needs=needs, task=task, method=method,
               gpus=1.0 if profile.train_device != "cpu" else 0.0, work=float(config.train_steps * config.batch_size))
