"""Flexiv Rizon 4s arm and a Grav-like parallel gripper as robosuite models.

Both are registered from outside robosuite, so ``robosuite.make(..., robots="Rizon4s")`` and
``gripper_types="GravGripper"`` work once ``robosuite_tasks`` is imported.
"""

import numpy as np
from robosuite.models.grippers import register_gripper
from robosuite.models.grippers.gripper_model import GripperModel
from robosuite.models.robots.manipulators.manipulator_model import ManipulatorModel
from robosuite.robots import register_robot_class

from phaforce_bench.lib.constants import GRIPPER_WIDTH_RANGE  # noqa: F401  (re-exported)
from robosuite_tasks.assets import asset_path

# Flexiv's home pose: flange at ~(0.687, -0.113, 0.284) m from the base, pointing straight down.
RIZON4S_HOME_QPOS = np.array([0.0, -0.69813, 0.0, 1.5708, 0.0, 0.69813, 0.0])
# TCP 0.15 m past the flange (Grav GN01), between the finger pads.
TCP_OFFSET = 0.15
FLANGE_REACH = 0.78  # m, Flexiv's rated reach of the Rizon 4s (base to flange)


@register_robot_class("FixedBaseRobot")
class Rizon4s(ManipulatorModel):
    """Flexiv Rizon 4s (7-DoF, 4 kg payload) with primitive link geometry."""

    arms = ["right"]

    def __init__(self, idn=0):
        super().__init__(asset_path("robots", "rizon4s", "robot.xml"), idn=idn)

    @property
    def default_base(self):
        return "RethinkMount"

    @property
    def default_gripper(self):
        return {"right": "GravGripper"}

    @property
    def default_controller_config(self):
        # robosuite instantiates this composite controller, but ContactRichEnv drives the arm
        # with its own CartesianImpedanceController (see robosuite_tasks/controller.py).
        return {"right": "default_panda"}

    @property
    def init_qpos(self):
        return RIZON4S_HOME_QPOS.copy()

    @property
    def base_xpos_offset(self):
        # Base behind the table edge, shifted by the wrist's fixed -0.113 m sideways offset so the
        # home TCP sits over the table's centre line.
        return {
            "bins": (-0.5, -0.1, 0),
            "empty": (-0.6, 0, 0),
            "table": lambda table_length: (-0.54, 0.113, 0),
        }

    @property
    def top_offset(self):
        return np.array((0, 0, 1.0))

    @property
    def _horizontal_radius(self):
        return 0.5

    @property
    def arm_type(self):
        return "single"


@register_gripper
class GravGripper(GripperModel):
    """Parallel gripper commanded by finger width in metres (0-0.10 m), with the flange F/T site."""

    def __init__(self, idn=0):
        super().__init__(asset_path("grippers", "grav_gripper.xml"), idn=idn)

    def format_action(self, action):
        # Width in metres -> the left finger's half-width target (the right finger is coupled).
        width = float(np.clip(np.asarray(action).reshape(-1)[0], *GRIPPER_WIDTH_RANGE))
        return np.array([width / 2.0])

    @property
    def init_qpos(self):
        return np.array([0.04, 0.04])

    @property
    def speed(self):
        return 0.0

    @property
    def dof(self):
        return 1

    @property
    def _important_geoms(self):
        return {
            "left_finger": ["finger_left_col", "finger_left_pad"],
            "right_finger": ["finger_right_col", "finger_right_pad"],
            "left_fingerpad": ["finger_left_pad"],
            "right_fingerpad": ["finger_right_pad"],
        }
