"""TablePress: the robosuite environment (importing this module registers it: robosuite.make("TablePress"))."""

from collections import OrderedDict

import numpy as np

from phaforce_tiny_task.constants import PRESS_FORCE, PRESS_HOLD_STEPS, PRESS_POINT, PRESS_RANGE, PRESS_TOLERANCE, \
    START_HEIGHT
from robosuite_tasks.contact_env import ContactRichEnv


class TablePress(ContactRichEnv):
    """Press the closed gripper onto the table at a marked point with 10 N for half a second.

    Task: lower the closed fingers onto the table at the press point and hold F_n = 10 N.
    Randomisation: the press point, +-3 cm in x and y around (0.15, 0).
    Success: the normal force has stayed within 10 +- 3 N for 12 consecutive control steps.
    """

    def _reset_task(self):
        offset = np.r_[self.rng.uniform(-PRESS_RANGE, PRESS_RANGE, 2), 0.0]
        self.press_point = np.array([*PRESS_POINT, self.table_offset[2]]) + offset
        self.pos_error, _ = self.perception_error()  # this episode's perception error, drawn once
        self.set_arm_to_tcp_pose(self.press_point + [0, 0, START_HEIGHT], [1.0, 0.0, 0.0, 0.0])
        self.sim.data.qpos[self.finger_qpos_idx] = 0.0
        self.sim.data.ctrl[self.gripper_actuator_id] = 0.0
        self.pressed_steps = 0
        self.pressed = False  # the press is done once it has held: lifting afterwards keeps the success

    def _perceived_object_state(self):
        return OrderedDict(press_point=self.press_point + self.pos_error)

    def task_geometry(self):
        return {**super().task_geometry(), "press_point": self.press_point.tolist()}

    def _post_action(self, action):
        on_target = abs(self.normal_force() - PRESS_FORCE) < PRESS_TOLERANCE
        self.pressed_steps = self.pressed_steps + 1 if on_target else 0
        self.pressed = self.pressed or self.pressed_steps >= PRESS_HOLD_STEPS
        return super()._post_action(action)

    def normal_force(self):
        return float(-self.wrench_sensor.last[2])  # the wrench is the external one on the tool: pressing reads F_z < 0

    def _check_success(self):
        return getattr(self, "pressed", False)

    def evaluate(self):
        out = super().evaluate()
        out["normal_force"] = self.normal_force()
        return out
