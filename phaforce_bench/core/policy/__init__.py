"""The policy interface shared by every method, their configs, profiles and the one checkpoint format."""

from phaforce_bench.core.policy.base import Chunk, FastOutput, Policy, PolicyConfig, TrainStage, apply_profile
from phaforce_bench.core.policy.checkpoint import load_policy, save_policy

__all__ = ["Chunk", "FastOutput", "Policy", "PolicyConfig", "TrainStage", "apply_profile", "load_policy", "save_policy"]
