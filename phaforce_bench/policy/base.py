"""One small interface for every method (LeRobot's shape): a config dataclass and a Policy module.

    policy.reset()                      start of an episode
    policy.plan(obs_seq) -> (H_a, 8)    Slow planner at f_s: an absolute action chunk (env actions)
    policy.correct(obs, slow_action, k) Fast corrector at f_c (methods with one): FastOutput
    policy.loss(batch) -> (loss, logs)  training

`obs_seq` holds the last n_obs_steps observations as phaforce_bench.data.obs_from_history builds
them: key -> (n_obs, ...) numpy arrays "wrench_hist", "proprio" (TCP position + rot6d + width) and
"object_state" (state mode) or "<camera>_image" (image mode): the same features the training batches
of phaforce_bench.data.SequenceDataset carry, from the same function.
"""

from dataclasses import dataclass, field, fields, replace
from typing import Optional

import numpy as np
from torch import nn


@dataclass
class PolicyConfig:
    """Paper defaults (Sec. IV-C); a profile overrides a few of them (see PROFILES)."""

    method: str = ""
    obs_mode: str = "image"  # "image" (three views) or "state" (perceived object state)
    cameras: tuple = ("wrist", "left", "right")
    n_obs_steps: int = 2  # observation frames conditioning the planner
    horizon: int = 16  # H_a, action chunk in control steps
    wrench_window: int = 36  # H_w
    action_dim: int = 10  # xyz + 6D rotation + width
    d_model: int = 1536  # d: 3 views x 512 (the state encoder produces the same size)
    force_hidden: int = 128  # channels of the TCN force encoder (the paper: "lightweight"; not given)
    d_force: int = 256  # d_f of the pooled force embedding f_t^emb (not given in the paper)
    unet_down_dims: tuple = (256, 512, 1024)
    diffusion_train_steps: int = 100
    diffusion_inference_steps: int = 10
    contact_future_window: int = 8  # K_f: y_t^c = OR_{i=1..K_f} contact_{t+i}
    phase_offset: int = 3  # delta: y_t^phase = phase_{t+delta}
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
    seed: int = 0

    def to_dict(self):
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data):
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{cls.__name__}: unknown config key(s) {unknown}")
        kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**kwargs)


# Named override sets of the paper-default configs (a profile is not a copy of the config).
PROFILES = {
    "paper": {},  # image obs, paper hyperparameters: for a GPU
    # U-Net widths: DP's up path never uses the full-resolution skip, so the half-resolution width
    # times H_a / 2 must exceed H_a x 10 action numbers or the net cannot even represent the chunk.
    # cpu: a few minutes per method and task on 2 cores (measured: BENCHMARKS.md).
    "cpu": {"obs_mode": "state", "d_model": 128, "unet_down_dims": (48, 96, 192), "force_hidden": 32,
            "d_force": 64, "batch_size": 64, "train_steps": 1500, "warmup_steps": 100, "lr": 5e-4, "checkpoint_every": 250},
    "quick": {"obs_mode": "state", "d_model": 64, "unet_down_dims": (48, 96, 192), "force_hidden": 32, "batch_size": 32,
              "train_steps": 600, "warmup_steps": 50, "lr": 3e-4, "checkpoint_every": 200},
    "smoke": {"obs_mode": "state", "d_model": 32, "unet_down_dims": (32, 64, 128), "force_hidden": 16, "batch_size": 8,
              "train_steps": 20, "warmup_steps": 2, "lr": 1e-3, "checkpoint_every": 10},
}


def apply_profile(config, profile):
    """`config` with the overrides of `profile`; a clear error for an unknown profile name."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}: expected one of {sorted(PROFILES)}")
    return replace(config, **PROFILES[profile])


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

    def __init__(self, config, shapes):
        """shapes: observation key -> per-step shape, e.g. {"object_state": (5,), "wrench_hist": (36, 6)}."""
        super().__init__()
        self.config = config
        self.shapes = {k: tuple(v) for k, v in shapes.items()}

    def reset(self):
        """Clear per-episode state (called by the executor at the start of each episode)."""

    def optimize_for_inference(self, enabled=True):
        """Let every submodule that offers one switch to its inference-time fast path (e.g. the
        diffusion head's frozen denoiser). Outputs stay those of the eager network; load_policy
        turns this on, training never uses it."""
        from phaforce_bench.nn.tracing import FrozenInference

        for module in self.modules():
            if isinstance(module, FrozenInference):
                module.optimize_for_inference(enabled)
        return self

    def loss(self, batch):
        raise NotImplementedError(f"{type(self).__name__} must implement loss(batch)")

    def plan(self, obs_seq):
        raise NotImplementedError(f"{type(self).__name__} must implement plan(obs_seq)")

    def correct(self, obs, slow_action, chunk_index):
        """Fast corrector at f_c; only methods with `has_corrector = True` are called."""
        return None
