"""One small interface for every method (LeRobot's shape): a config dataclass and a Policy module.

    Policy(config, shapes, task)        task: the TaskSpec (phase names, K, subspace masks B_k, teachers)
    policy.reset()                      start of an episode
    policy.plan(obs_seq) -> Chunk       Slow planner at f_s: an absolute action chunk (H_a, 8) of env
                                        actions, plus an optional method payload (e.g. RDP's latent)
    policy.correct(obs, slow_action, k, chunk)
                                        Fast corrector at f_c (methods with one): FastOutput; `chunk` is
                                        the chunk executing now (after latency matching), k its index
    policy.loss(batch) -> (loss, logs)  training; methods with several stages implement stage_loss
    policy.training_stages()            ordered TrainStages (default: one, "main")
    policy.begin_stage(name, data)      before a stage's first step (e.g. fit a normaliser on its inputs)
    Policy.dataset_fields               optional SequenceDataset fields the method trains on

`obs_seq` holds the last n_obs_steps observations as phaforce_bench.core.data.obs_from_history builds
them: key -> (n_obs, ...) numpy arrays "wrench_hist", "proprio" (TCP position + rot6d + width) and
"object_state" (state mode) or "<camera>_image" (image mode): the same features the training batches
of phaforce_bench.core.data.SequenceDataset carry, from the same function.
"""

from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar, Optional

import numpy as np
import torch
from torch import nn

from phaforce_bench.lib.checks import check_height_jitter
from phaforce_bench.lib.constants import GRIPPER_OBS, POLICY_ACTION_DIM, WRENCH_WINDOW, proprio_dim


# Field metadata of a config field added after records existed: at its default (the behaviour before it) it is
# left out of the recipe (recipe_dict), so a training recorded before it and one after are the same recipe.
ADDED_LATER = {"added_later": True}


@dataclass
class PolicyConfig:
    """Paper defaults (Sec. IV-C); a profile overrides a few of them (see PROFILES)."""

    method: str = ""
    obs_mode: str = "image"  # "image" (three views) or "state" (perceived object state)
    cameras: tuple = ("wrist", "left", "right")
    n_obs_steps: int = 2  # observation frames conditioning the planner
    # What the planner's proprio s_t says of the gripper: "none" or "width" (its measured opening). The
    # paper leaves s_t's content open; seen, the width feeds the planner's own gripper errors back (a width
    # a few mm below open only ever means "closing" in the demonstrations) and DP closes in mid-air, so the
    # default hides it (see docs/methods/dp.md).
    gripper_obs: str = "none"
    # How the gripper is commanded: "width" (any opening) or "levels" (the task's declared
    # TaskSpec.gripper_levels: targets and executed commands snapped to the nearest level).
    gripper_command: str = "width"
    horizon: int = 16  # H_a, action chunk in control steps
    wrench_window: int = WRENCH_WINDOW  # H_w
    action_dim: int = POLICY_ACTION_DIM  # xyz + 6D rotation + width
    d_model: int = 1536  # d: 3 views x 512 (the state encoder produces the same size)
    unet_down_dims: tuple = (256, 512, 1024)
    diffusion_train_steps: int = 100
    diffusion_inference_steps: int = 10
    # optimisation (Diffusion Policy's recipe)
    batch_size: int = 64
    lr: float = 1e-4
    weight_decay: float = 1e-6
    betas: tuple = (0.95, 0.999)
    warmup_steps: int = 500
    train_steps: int = 100_000
    ema_power: float = 0.75
    ema_max_decay: float = 0.9999
    checkpoint_every: int = 1000
    keep_checkpoints: tuple = ()  # steps at which policy.pt is also kept as policy_step<N>.pt (learning curves)
    seed: int = 0
    # World-height augmentation (a recipe beyond the paper, m; 0 = none, the paper's): each training sample's
    # absolute heights (the TCP's in s_t and in the action targets, the task's object heights,
    # TaskSpec.object_height_dims) shift by one offset drawn from U(-h, h), as if the scene stood that much higher,
    # so no learned cue can read contact from the absolute height (the demonstrations hold the board's fixed).
    height_jitter: float = field(default=0.0, metadata=ADDED_LATER)
    # Method-specific profile overrides, merged over PROFILES by apply_profile (a subclass sets its own).
    profiles: ClassVar[dict] = {}
    # Method-specific overrides by profile and training task, merged over TASK_PROFILES': {profile: {task: {...}}}.
    task_profiles: ClassVar[dict] = {}

    def __post_init__(self):
        for name, allowed in (("obs_mode", ("image", "state")), ("gripper_obs", GRIPPER_OBS),
                              ("gripper_command", ("width", "levels"))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}={getattr(self, name)!r}: expected one of {allowed}")
        check_height_jitter(self.height_jitter, self.obs_mode)

    def to_dict(self):
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def recipe_dict(self):
        """to_dict() less the fields added later (ADDED_LATER) that hold their default: what a recipe's hash and a
        results folder's check compare, so configs recorded before such a field and after it agree."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if not (f.metadata.get("added_later") and getattr(self, f.name) == f.default)}

    @classmethod
    def from_dict(cls, data):
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{cls.__name__}: unknown config key(s) {unknown}")
        kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**kwargs)


# Named override sets of the paper-default configs (a profile is not a copy of the config). These
# set the shared fields; a method's config class adds its own fields' overrides in `profiles`.
PROFILES = {
    "paper": {},  # image obs, paper hyperparameters: for a GPU
    # U-Net widths: DP's up path never uses the full-resolution skip, so the half-resolution width
    # times H_a / 2 must exceed H_a x 10 action numbers or the net cannot even represent the chunk.
    # cpu: a state-mode recipe that trains a planner per task on one CPU core; 6000 steps (~10-20 epochs of 80
    # demos, where the validation loss flattens); the 1500- and 3000-step checkpoints are kept for the learning
    # curves (see docs/running_a_study.md).
    "cpu": {"obs_mode": "state", "d_model": 128, "unet_down_dims": (48, 96, 192),
            "batch_size": 64, "train_steps": 6000, "warmup_steps": 100, "lr": 5e-4, "checkpoint_every": 250,
            "keep_checkpoints": (1500, 3000)},
    # quick: `run --profile quick`'s budget (<= 20 min for the whole run on 2 cores): the cpu networks, a third of
    # its steps. Too few to solve wiping, enough for the force figures (see docs/running_a_study.md).
    "quick": {"obs_mode": "state", "d_model": 128, "unet_down_dims": (48, 96, 192), "batch_size": 64,
              "train_steps": 2000, "warmup_steps": 100, "lr": 5e-4, "checkpoint_every": 250},
    "smoke": {"obs_mode": "state", "d_model": 32, "unet_down_dims": (32, 64, 128), "batch_size": 8,
              "train_steps": 20, "warmup_steps": 2, "lr": 1e-3, "checkpoint_every": 10},
}


# A profile's overrides for the policies of one task, by the task whose demonstrations train them (TaskSpec.demo_task:
# Wipe-OOD's policy is Wipe-ID's): shared fields only, the same for every method, so the comparison stays fair.
# cpu, wiping: twice the planner's budget, since wiping's longer episodes are still learning at 6000 steps (that
# checkpoint is kept for the learning curve). And the gripper seen as the grasp window's bit (on only while the
# fingers hold a sponge-sized object): with the width hidden the policies stall or grasp again at the sponge (see
# docs/tasks/wipe-id.md).
TASK_PROFILES = {
    "cpu": {"wipe-id": {"train_steps": 12000, "keep_checkpoints": (1500, 3000, 6000), "gripper_obs": "grasp_window"}},
}


def apply_profile(config, profile, task=None):
    """`config` with the overrides of `profile` (shared, then the config class's own, then the profile's for the
    training task `task`, TASK_PROFILES, then the config class's for that task, task_profiles); a clear error for an
    unknown profile name."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}: expected one of {sorted(PROFILES)}")
    config = replace(config, **PROFILES[profile], **type(config).profiles.get(profile, {}))
    for_task = {**TASK_PROFILES.get(profile, {}).get(task, {}),
                **type(config).task_profiles.get(profile, {}).get(task, {})}
    return replace(config, **for_task) if for_task else config


@dataclass(frozen=True)
class TrainStage:
    """One stage of a method's training (phaforce_bench.core.training runs them in order).

    name: passed to Policy.stage_loss(name, batch); "main" for single-stage methods.
    trainable: names of the policy's submodules this stage trains (prefixes of parameter names);
        empty = every parameter no earlier stage trained. Earlier stages' modules are frozen.
    overrides: config fields for this stage only (train_steps, lr, warmup_steps, batch_size, ...).
    """

    name: str = "main"
    trainable: tuple = ()
    overrides: dict = field(default_factory=dict)


@dataclass
class Chunk:
    """What the Slow planner returns: an action chunk and whatever the method's corrector needs of it.

    actions: (H_a, 8) absolute env actions a_{t..t+H_a-1}.
    payload: method-specific (e.g. RDP's latent), handed back to correct() while this chunk executes.
    """

    actions: np.ndarray
    payload: Any = None

    def __post_init__(self):
        self.actions = np.asarray(self.actions, dtype=np.float64)
        if self.actions.ndim != 2 or self.actions.shape[1] != 8 or len(self.actions) == 0:
            raise ValueError(f"a chunk's actions have shape {self.actions.shape}: expected (H_a, 8) absolute env "
                             f"actions (position 3, quaternion xyzw 4, width 1), H_a >= 1")

    @classmethod
    def of(cls, planned):
        """A Chunk from what plan() returned: a Chunk, or a bare (H_a, 8) array (no payload)."""
        return planned if isinstance(planned, cls) else cls(planned)

    def __len__(self):
        return len(self.actions)

    def __getitem__(self, index):
        return self.actions[index]

    def __array__(self, dtype=None, copy=None):  # np.asarray(chunk) is its actions
        return self.actions if dtype is None else self.actions.astype(dtype)


@dataclass
class FastOutput:
    """What a Fast corrector returns at one control step.

    delta_xi: residual twist delta_xi_t (6,) in the TCP frame (PhaForce), integrated and composed by
        the executor as T = T_slow o Delta T_fast; or
    action: an absolute 8-D action replacing the slow one (RDP's force-conditioned decoder).
    contact_prob / phase_belief: p_t^c and p_t where the method predicts them (recorded, and p_t^c gates the leak).
    """

    delta_xi: Optional[np.ndarray] = None
    action: Optional[np.ndarray] = None
    contact_prob: float = 0.0
    phase_belief: Optional[np.ndarray] = None
    extras: dict = field(default_factory=dict)


class Policy(nn.Module):
    """Base of every method. Subclasses set `name`, `config_class` and implement loss and plan."""

    name = ""
    config_class = PolicyConfig
    has_corrector = False
    # Whether its corrector emits residual twists delta_xi (integrated and composed on the slow pose by the executor)
    # rather than absolute actions or nothing: executor version 3 changed only what such a corrector is shown.
    residual_corrector = False
    # Optional SequenceDataset fields the method trains on, beyond obs / action / action_is_pad:
    # "labels" (contact, phase), "label_targets" (contact_target, phase_target), "wrench_future".
    dataset_fields: tuple = ()
    # How the tables show the method (phaforce_bench.reporting reads these through the registry):
    label: ClassVar[str] = ""  # its row label, e.g. "DP (force-concat)"; the method's name where not set
    # Its place among the rows: the project's methods number the paper's order; None (any other method) comes
    # after them, by name.
    table_order: ClassVar[Optional[int]] = None
    # Which of the paper's tables list its row: "main" (Table main), "wiping" (the Wipe-ID / Wipe-OOD tables),
    # "ablation" (Table ablation and the variants table). The tables of every evaluated method (failure modes,
    # seated, paired comparisons, sweeps) list it whatever it declares.
    tables: ClassVar[tuple] = ("main", "wiping")

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # A subclass that names a new method (e.g. dp_force from dp) does not take over its parent's row.
        if "name" in cls.__dict__:
            for attr, default in (("label", cls.name), ("table_order", None), ("tables", Policy.tables)):
                if attr not in cls.__dict__:
                    setattr(cls, attr, default)

    def __init__(self, config, shapes, task=None):
        """shapes: observation key -> per-step shape, e.g. {"object_state": (5,), "wrench_hist": (36, 6)}.
        task: the TaskSpec the policy is for (its phases, subspaces B_k and teachers); the checkpoint
        records it, and load_policy refuses a task with other phases."""
        super().__init__()
        self.config = config
        self.shapes = {k: tuple(v) for k, v in shapes.items()}
        self.task = task
        want = (proprio_dim(config.gripper_obs),)
        if "proprio" in self.shapes and self.shapes["proprio"] != want:
            raise ValueError(f"shapes['proprio']={self.shapes['proprio']}: expected {want} with gripper_obs="
                             f"{config.gripper_obs!r} (s_t = position 3 + rot6d 6"
                             f"{', no width' if config.gripper_obs == 'none' else ' + gripper 1'})")

    # A variant built from another method's trained policy instead of its own training run (e.g. PhaForce w/o
    # Fast from PhaForce, whose first stages it would reproduce bit for bit): that method's name; see derive.
    derived_from: Optional[str] = None

    @classmethod
    def derive(cls, trained):
        """This variant from `trained`, a finished policy of `derived_from`: the trained config with the variant's
        own defaults where they differ from the source method's (e.g. use_fast=False), and the trained weights of
        every module the variant has. A variant with a module the source lacks cannot be derived."""
        if cls.derived_from is None or trained.name != cls.derived_from:
            raise ValueError(f"{cls.name} is derived from {cls.derived_from!r} policies, not from {trained.name!r}")
        source, mine = type(trained.config)().to_dict(), cls.config_class().to_dict()
        changes = {k: v for k, v in mine.items() if source.get(k) != v}
        config = cls.config_class.from_dict({**trained.config.to_dict(), **changes})
        derived = cls(config, trained.shapes, trained.task)
        weights, own = trained.state_dict(), derived.state_dict()
        missing = sorted(k for k in own if k not in weights)
        if missing:
            raise ValueError(f"{cls.name} has weights {trained.name} does not ({missing[:3]}...): it must be trained")
        derived.load_state_dict({k: weights[k] for k in own}, strict=True)
        return derived.eval()

    @classmethod
    def dataset_options(cls, config):
        """Keyword arguments for SequenceDataset beyond the shared ones: the fields this method trains on
        and, where it uses them, their windows (e.g. contact_future_window K_f, phase_offset delta)."""
        return {"fields": tuple(cls.dataset_fields)}

    def training_stages(self):
        """Ordered training stages (TrainStage); one, "main", by default."""
        return (TrainStage(),)

    def begin_stage(self, stage, train_data):
        """Called once before training stage `stage` takes its first step, with the earlier stages' EMA
        weights loaded (not again on a resume inside the stage: what it sets lives in the saved weights).
        E.g. RDP fits its latent normaliser by encoding the dataset with the trained tokenizer."""

    def stage_loss(self, stage, batch):
        """(loss, logs) of training stage `stage`; single-stage methods implement loss(batch)."""
        return self.loss(batch)

    def fit_normalizer(self, stats):
        """Fit normalisation statistics (kept inside the state_dict) from SequenceDataset.stats()
        arrays: the fields of `self.normalizer` (a phaforce_bench.core.nn.normalizer.Normalizer), where the
        method has one; a method without a normalizer ignores them."""
        normalizer = getattr(self, "normalizer", None)
        if normalizer is not None:
            normalizer.fit({k: stats[k] for k in normalizer})

    def reset(self):
        """Clear per-episode state (called by the executor at the start of each episode)."""

    def optimize_for_inference(self, enabled=True):
        """Let every submodule that offers one switch to its inference-time fast path (e.g. the
        diffusion head's frozen denoiser). Outputs stay those of the eager network; load_policy
        turns this on, training never uses it."""
        from phaforce_bench.core.nn.tracing import FrozenInference

        for module in self.modules():
            if isinstance(module, FrozenInference):
                module.optimize_for_inference(enabled)
        return self

    @property
    def device(self):
        """Where the policy's weights are (train --device moves them; evaluation is on the CPU unless moved): its
        inference puts the observations there."""
        tensor = next(iter(self.parameters()), None)
        if tensor is None:
            tensor = next(iter(self.buffers()), None)
        return tensor.device if tensor is not None else torch.device("cpu")

    def diffusion_heads(self):
        from phaforce_bench.core.nn.diffusion import DiffusionHead

        return [m for m in self.modules() if isinstance(m, DiffusionHead)]

    def set_inference_steps(self, steps):
        """Sample with `steps` DDIM steps in every diffusion head (an evaluation-time choice: the
        training schedule is unchanged). The run record names the count used."""
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"inference steps={steps!r}: expected an integer >= 1")
        for head in self.diffusion_heads():
            if steps > head.scheduler.config.num_train_timesteps:
                raise ValueError(f"inference steps={steps}: at most the {head.scheduler.config.num_train_timesteps} "
                                 f"training timesteps")
            head.inference_steps = steps
        return self

    def loss(self, batch):
        raise NotImplementedError(f"{type(self).__name__} must implement loss(batch)")

    def plan(self, obs_seq):
        raise NotImplementedError(f"{type(self).__name__} must implement plan(obs_seq)")

    def correct(self, obs, slow_action, chunk_index, chunk):
        """Fast corrector at f_c; only methods with `has_corrector = True` are called.

        chunk: the Chunk executing now (None before the first arrives), chunk_index the step within it."""
        return None
