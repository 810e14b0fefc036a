"""Configuration of Diffusion Policy: the shared paper defaults, no force input."""

from dataclasses import dataclass

from phaforce_bench.policy.base import PolicyConfig


@dataclass
class DPConfig(PolicyConfig):
    method: str = "dp"
    use_force: bool = False  # DP (force-concat) sets this: concatenate the pooled force embedding f_t^emb
