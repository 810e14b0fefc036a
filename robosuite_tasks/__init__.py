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

# The tasks' environments (importing a class registers it with robosuite). Their declarations
# (robosuite_tasks/<task>/spec.py) are found through the entry points of setup.cfg.
from robosuite_tasks.drawer import env as _drawer_env  # noqa: E402,F401
from robosuite_tasks.plug_in import env as _plug_in_env  # noqa: E402,F401
from robosuite_tasks.wiping import env as _wiping_env  # noqa: E402,F401
from robosuite_tasks.gym_env import register_gym_envs  # noqa: E402

register_gym_envs()  # every registered task (entry points included) under phaforce_bench/<gym_id>

__all__ = ["ContactRichEnv"]
