"""The two conversions every planner makes at inference: numpy observations in, env actions out."""

import numpy as np
import torch

from phaforce_bench.lib.constants import GRIPPER_WIDTH_RANGE
from phaforce_bench.lib.geometry import action10_to_action8


def obs_tensors(obs_seq, device=None):
    """dict of (n_obs, ...) numpy arrays -> dict of (1, n_obs, ...) tensors on `device` (the policy's: Policy.device)
    (images stay uint8, the rest float32)."""
    obs = {k: torch.as_tensor(np.asarray(v))[None].to(device) for k, v in obs_seq.items()}
    return {k: v if v.dtype == torch.uint8 else v.float() for k, v in obs.items()}


def to_numpy(tensor):
    """A tensor on any device -> a float64 numpy array (what the executor and the env take)."""
    return tensor.detach().cpu().double().numpy()


def env_actions(chunk10):
    """(H_a, 10) tensor of real 10-D actions -> (H_a, 8) env actions, the width clipped to the gripper's range."""
    actions = action10_to_action8(to_numpy(chunk10))
    actions[:, 7] = np.clip(actions[:, 7], *GRIPPER_WIDTH_RANGE)
    return actions
