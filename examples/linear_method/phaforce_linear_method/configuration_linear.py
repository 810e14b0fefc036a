"""Configuration of Linear: the shared PolicyConfig (paper defaults, profiles) plus the method's own field."""

from dataclasses import dataclass
from typing import ClassVar

from phaforce_bench.core.policy import PolicyConfig


@dataclass
class LinearConfig(PolicyConfig):
    method: str = "linear"
    obs_mode: str = "state"  # a linear map of the perceived object state: no image encoder
    use_wrench: bool = True  # also feed the latest F/T reading of each observation frame
    # Overrides of this method's own fields by profile (merged over the shared PROFILES): none needed here.
    profiles: ClassVar[dict] = {}
