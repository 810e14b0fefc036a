"""Baseline policies, each a folder with a config and a model (LeRobot's shape).

Importing this package registers them with phaforce_bench.policy (so checkpoints load by name).
"""

from baselines.dp.modeling_dp import DiffusionPolicy  # noqa: F401
from baselines.dp_force.modeling_dp_force import DiffusionPolicyForceConcat  # noqa: F401
