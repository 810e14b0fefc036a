"""DP (force-concat): the paper's baseline (ii), naive wrench concatenation into DP's condition."""

from baselines.dp.modeling_dp import DiffusionPolicy
from baselines.dp_force.configuration_dp_force import DPForceConfig


class DiffusionPolicyForceConcat(DiffusionPolicy):
    name = "dp_force"
    label = "DP (force-concat)"
    table_order = 20
    config_class = DPForceConfig
