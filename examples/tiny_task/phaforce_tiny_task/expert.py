"""TablePressExpert: the scripted demonstrator `collect` runs (it sees the observation and the perceived state only)."""

import numpy as np

from phaforce_bench.core.expert import ScriptedExpert
from phaforce_tiny_task.constants import CONTACT_THRESHOLD, EXPERT_STIFFNESS_Z, PRESS_FORCE, PRESS_HOLD_STEPS

DESCENT_SPEED = 0.004  # m per control step of the commanded point while approaching (0.1 m/s)
PRESS_STEPS = 2 * PRESS_HOLD_STEPS + 12  # control steps pressing: twice what success needs, plus settling
LIFT = 0.03  # m above the contact height when done
LIFT_STEPS = 12


class TablePressExpert(ScriptedExpert):
    """approach: a point descending at 0.1 m/s until contact; press: target 1 cm below the contact height
    (K_z x 1 cm = 10 N); done: lift."""

    def _reset(self, obs):
        self.point = self.env.perceived_state()["press_point"]
        self.start_z, self.quat = obs["tcp_pose"][2], obs["tcp_pose"][3:]
        self.phase, self.z_contact, self.count = "approach", None, 0

    def _act(self, obs):
        pos, normal_force = obs["tcp_pose"][:3], -obs["wrench"][2]
        if self.phase == "approach":
            if normal_force > CONTACT_THRESHOLD:
                self.phase, self.z_contact = "press", pos[2]
            target_z = self.start_z - DESCENT_SPEED * (self.t + 1)
        if self.phase == "press":
            self.count += 1
            target_z = self.z_contact - PRESS_FORCE / EXPERT_STIFFNESS_Z
            if self.count > PRESS_STEPS:
                self.phase, self.count = "done", 0
        if self.phase == "done":
            self.count += 1
            self.done = self.count > LIFT_STEPS
            target_z = self.z_contact + LIFT
        return np.array([self.point[0], self.point[1], target_z]), self.quat, 0.0  # position, orientation, width
