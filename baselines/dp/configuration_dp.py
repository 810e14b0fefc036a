"""Configuration of Diffusion Policy: the shared paper defaults, no force input."""

from dataclasses import dataclass
from typing import ClassVar

from phaforce_bench.core.policy.base import PolicyConfig


@dataclass
class DPConfig(PolicyConfig):
    method: str = "dp"
    use_force: bool = False  # DP (force-concat) sets this: concatenate the pooled force embedding f_t^emb
    force_hidden: int = 128  # channels of the TCN force encoder (the paper: "lightweight"; not given)
    d_force: int = 256  # d_f of the pooled force embedding f_t^emb (not given in the paper)
    # Predict each chunk step's gripper level (TaskSpec.gripper_levels) with a classification head
    # instead of taking the diffusion's width channel (phaforce_bench/core/nn/gripper.py).
    gripper_head: bool = False
    profiles: ClassVar[dict] = {
        "cpu": {"force_hidden": 32, "d_force": 64},
        "quick": {"force_hidden": 32, "d_force": 64},
        "smoke": {"force_hidden": 16},
    }
