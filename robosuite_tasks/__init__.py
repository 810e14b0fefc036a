"""robosuite models and environments of phaforce-bench.

Importing this package registers the `Rizon4s` robot, the `GravGripper` and the task
environments with robosuite (robosuite.make) and with Gymnasium (gymnasium.make).
"""

import os

# Headless rendering: EGL (Mesa) works on CPU-only machines; set MUJOCO_GL=osmesa as a fallback.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

from robosuite_tasks import rizon4s  # noqa: E402,F401  (registers robot + gripper)
from robosuite_tasks.contact_env import ContactRichEnv  # noqa: E402

# The tasks: each module defines its environment(s) and registers its TaskSpec and Gymnasium id.
from robosuite_tasks import drawer, plug_in, wiping  # noqa: E402,F401
from robosuite_tasks.gym_env import register_gym_envs  # noqa: E402

register_gym_envs()  # every registered task (entry points included) under phaforce_bench/<gym_id>

__all__ = ["ContactRichEnv"]
