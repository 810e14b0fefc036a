"""`phaforce-bench train` (application layer): a method, a dataset file and a profile -> a trained run folder.

The loop itself (stages, EMA, schedule, resumable state, log) is the library's phaforce_bench.core.training;
this module assembles one run: the method's config under a profile, the 90 / 10 demo split, the
datasets with the fields the method asks for, the normaliser, the task the policy is for.
"""

import typing
from dataclasses import fields

from phaforce_bench.core.training import train
from phaforce_bench.core.training.rng import seed_everything


def _type_ok(value, kind):
    """Whether a JSON-parsed override fits a config field of type `kind` (int for a float, a list for a tuple)."""
    if kind is bool:
        return isinstance(value, bool)
    if isinstance(value, bool):
        return False
    if kind is float:
        return isinstance(value, (int, float))
    if kind is tuple:
        return isinstance(value, (list, tuple))
    return not isinstance(kind, type) or isinstance(value, kind)


def check_overrides(config_class, overrides):
    """Refuse, before any work, an override (--set KEY=VALUE) of a field `config_class` lacks or of the wrong type:
    a ValueError naming --set, the key and the field's type (or the known fields). A tuple field's elements are
    typed by its default's (betas: numbers, cameras: strings), where the default has any."""
    hints = typing.get_type_hints(config_class)
    known = {f.name: hints.get(f.name, f.type) for f in fields(config_class)}
    defaults = config_class()
    for key, value in overrides.items():
        if key not in known:
            raise ValueError(f"--set {key}: {config_class.__name__} has no field {key!r}; known: "
                             f"{', '.join(sorted(known))}")
        kind = known[key]
        if not _type_ok(value, kind):
            raise ValueError(f"--set {key}={value!r}: {config_class.__name__}.{key} expects "
                             f"{getattr(kind, '__name__', kind)}, got {type(value).__name__}")
        default = getattr(defaults, key)
        if kind is tuple and default:
            element = type(default[0])
            for item in value:
                if not _type_ok(item, element):
                    raise ValueError(f"--set {key}={value!r}: {config_class.__name__}.{key} holds {element.__name__}s "
                                     f"(default {list(default)}), got {item!r}")


def resolved_config(method, profile, overrides=None, task=None):
    """The config `method` trains with under `profile` for `task` (a task name or TaskSpec: the profile's overrides
    for its demonstration task, TASK_PROFILES) and the overrides (--set, --obs, --seed), checked (check_overrides):
    what a training run's config.json records."""
    from phaforce_bench.core.policy import apply_profile
    from phaforce_bench.core.registry import get_task, method_class
    from phaforce_bench.lib.spec import TaskSpec

    demo_task = None if task is None else (task if isinstance(task, TaskSpec) else get_task(task)).demo_task
    config = apply_profile(method_class(method).config_class(), profile, demo_task)
    if overrides:
        check_overrides(type(config), overrides)
        config = type(config).from_dict({**config.to_dict(), **overrides})
    return config


class TrainingSetup(typing.NamedTuple):
    """What a training of `method` on a dataset starts from (build_training)."""

    policy: object  # the method's network, initialised from config.seed, its normaliser fitted on train_data
    config: object
    spec: object  # the task trained for
    demo_spec: object  # the task whose demonstrations it trains on (TaskSpec.demo_task)
    train_data: object
    val_data: object  # None without validation demonstrations


def build_training(method, data, task=None, profile="cpu", overrides=None):
    """The policy, config and datasets a training of `method` on the dataset file `data` starts from (train_method's,
    and any benchmark that times a training step). The demonstrations are split 90 / 10 into training and validation
    (seeded by the config) and the normaliser is fitted on the training split."""
    from phaforce_bench.core.data import SequenceDataset, split_demos
    from phaforce_bench.core.dataset import read_metadata
    from phaforce_bench.core.registry import get_task, method_class
    from phaforce_bench.lib.spec import TaskSpec

    cls = method_class(method)
    task = read_metadata(data)["task"] if task is None else task
    spec = task if isinstance(task, TaskSpec) else get_task(task)
    demo_spec = spec if spec.demo_task == spec.name else get_task(spec.demo_task)
    config = resolved_config(method, profile, overrides, task=demo_spec)
    train_demos, val_demos = split_demos(data, val_fraction=0.1, seed=config.seed)
    levels = None
    if config.gripper_command == "levels":
        if not demo_spec.gripper_levels:
            raise ValueError(f"gripper_command='levels' needs the task's gripper levels; {demo_spec.name!r} declares "
                             f"none (TaskSpec.gripper_levels)")
        levels = demo_spec.gripper_levels
    kw = dict(task=demo_spec, obs_mode=config.obs_mode, cameras=config.cameras, n_obs_steps=config.n_obs_steps,
              horizon=config.horizon, wrench_window=config.wrench_window, gripper_obs=config.gripper_obs,
              gripper_levels=levels, **cls.dataset_options(config))
    # the augmentation trains; the validation loss reads the demonstrations as they are
    train_data = SequenceDataset(data, demos=train_demos, height_jitter=config.height_jitter, **kw)
    val_data = SequenceDataset(data, demos=val_demos, **kw) if val_demos else None
    # The initial weights come from config.seed: torch seeds its default generator randomly at start-up,
    # so without this two runs of the same command trained different networks.
    seed_everything(config.seed)
    policy = cls(config, train_data.shapes(), spec)
    policy.fit_normalizer(train_data.stats())
    return TrainingSetup(policy, config, spec, demo_spec, train_data, val_data)


def train_method(method, data, out_dir, task=None, profile="cpu", overrides=None, resume=False, progress=True,
                 log=print, device="cpu"):
    """Train `method` on the dataset file `data` with a profile: the path of `phaforce-bench train`.

    build_training makes the policy and the 90 / 10 split, and `train` runs. overrides: config fields set on top
    of the profile (e.g. {"train_steps": 800}). task: a registered task name or TaskSpec; the
    dataset must be of that task's demonstration task (`TaskSpec.demo_task`: wipe-ood trains on
    wipe-id demonstrations; default: the task the file records). device: where the networks train ("cpu",
    "cuda", "cuda:1"; checked before any work). Returns (policy, summary).
    """
    device = check_device(device)
    setup = build_training(method, data, task, profile, overrides)
    spec, demo_spec = setup.spec, setup.demo_spec
    meta = {"profile": profile, "task": spec.name, "train_task": demo_spec.name, "data": str(data)}
    summary = train(setup.policy, setup.train_data, out_dir, val_data=setup.val_data, resume=resume,
                    progress=progress, log=log, meta=meta, device=device)
    return setup.policy, {**summary, "method": method, "profile": profile, "task": spec.name,
                          "train_task": demo_spec.name}


# ---------------------------------------------------------------- `phaforce-bench train`
def check_device(device):
    """A torch device this machine has, else a clear error naming it; "auto": cuda where there is one, else cpu."""
    import torch

    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"--device {device!r}: not a torch device (expected cpu, cuda or cuda:N)") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"--device {device}: this machine has no CUDA device (torch {torch.__version__}); use cpu")
    if dev.type not in ("cpu", "cuda"):
        raise ValueError(f"--device {device}: expected cpu, cuda or cuda:N")
    return str(dev)


def add_arguments(p):
    from phaforce_bench.app.options import COUNT, SEED, add_import_option, config_override

    p.add_argument("--method", required=True, help="a registered method (phaforce-bench methods lists them)")
    p.add_argument("--task", required=True)
    p.add_argument("--data", required=True, help="dataset from phaforce-bench collect")
    p.add_argument("--profile", default="cpu", help="smoke, quick, cpu or paper")
    p.add_argument("--out", required=True, help="run folder (policy.pt, train_state.pt, log.csv)")
    p.add_argument("--steps", type=COUNT, help="override the profile's training steps")
    p.add_argument("--obs", choices=("state", "image"), help="override the profile's observation mode")
    p.add_argument("--seed", type=SEED, help="the training seed (the config's seed: the demonstrations' 90/10 split, "
                                             "the initial weights, the batch order, the noise; default the "
                                             "profile's, 0); `run --train-seeds N` trains seeds 0 .. N-1")
    p.add_argument("--set", action="append", default=[], type=config_override, metavar="KEY=VALUE",
                   help="override one config field on top of the profile (VALUE as JSON, else a string), "
                        "e.g. --set gripper_obs=none --set train_steps=3000")
    p.add_argument("--resume", action="store_true", help="continue the run in --out after a kill")
    p.add_argument("--device", default="cpu", help="where the networks train: cpu (default), cuda, cuda:N or auto (a "
                                                  "GPU if there is one); the checkpoint loads on the CPU for "
                                                  "evaluation whatever trained it")
    p.add_argument("--resume-if-present", action="store_true",
                   help="continue the run in --out if there is one, else start it (the runner's form); a finished "
                        "run is left as it is")
    add_import_option(p)


def main(args):
    import json
    from pathlib import Path

    from phaforce_bench.app.options import run_imports
    from phaforce_bench.lib.io import check_writable

    check_writable(Path(args.out) / "policy.pt", "--out")
    run_imports(args)
    overrides = {k: v for k, v in (("train_steps", args.steps), ("obs_mode", args.obs), ("seed", args.seed))
                 if v is not None}
    overrides.update(dict(args.set))
    resume = args.resume or (args.resume_if_present and (Path(args.out) / "train_state.pt").exists())
    _, summary = train_method(args.method, args.data, args.out, task=args.task, profile=args.profile,
                              overrides=overrides, resume=resume, device=args.device)
    print(json.dumps(summary))
