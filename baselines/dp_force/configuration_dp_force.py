"""Configuration of DP (force-concat): DP's, with the TCN force embedding in the condition."""

from dataclasses import dataclass

from baselines.dp.configuration_dp import DPConfig


@dataclass
class DPForceConfig(DPConfig):
    method: str = "dp_force"
    use_force: bool = True
