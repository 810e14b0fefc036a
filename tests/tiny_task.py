"""A tiny sixth task, as docs/adding_a_task.md builds it: press the closed gripper onto the table.

One environment class, one declaration, one expert, one labeller - the whole recipe for a task, here
in one module for the tests. It registers at run time (register_task), as a notebook would; a task
package declares an entry point instead (robosuite_tasks/<task>/spec.py, setup.cfg).
"""

from collections import OrderedDict

import numpy as np

from phaforce_bench.core.expert import ScriptedExpert
from phaforce_bench.core.registry import register_task
from phaforce_bench.lib.spec import Phase, TaskSpec, force_tracking_teacher
from robosuite_tasks.contact_env import ContactRichEnv

PRESS_FORCE = 10.0  # N, the target normal force
PRESS_TOLERANCE = 3.0  # N
PRESS_HOLD_STEPS = 12  # control steps within tolerance for success (0.5 s)
START_HEIGHT = 0.09  # m, TCP above the table at reset
FINGERTIP_BELOW_TCP = 0.006
CONTACT_THRESHOLD = 2.0  # N, labeller
PHASES = ("approach", "press", "done")  # the phase label is an index into this tuple


class TablePress(ContactRichEnv):
    """Press the closed gripper onto the table at a marked point with 10 N for half a second.

    Randomisation: the press point, +-3 cm in x and y around (0.15, 0).
    Success: the normal force has stayed within 10 +- 3 N for 12 consecutive control steps.
    """

    def _reset_task(self):
        self.press_point = np.array([0.15, 0.0, self.table_offset[2]]) + np.r_[self.rng.uniform(-0.03, 0.03, 2), 0.0]
        self.pos_error, _ = self.perception_error()
        self.set_arm_to_tcp_pose(self.press_point + [0, 0, START_HEIGHT], [1.0, 0.0, 0.0, 0.0])
        self.sim.data.qpos[self.finger_qpos_idx] = 0.0
        self.sim.data.ctrl[self.gripper_actuator_id] = 0.0
        self.pressed_steps = 0
        self.achieved = False

    def _perceived_object_state(self):
        return OrderedDict(press_point=self.press_point + self.pos_error)

    def task_geometry(self):
        return {**super().task_geometry(), "press_point": self.press_point.tolist()}

    def _post_action(self, action):
        ok = abs(-self.wrench_sensor.last[2] - PRESS_FORCE) < PRESS_TOLERANCE
        self.pressed_steps = self.pressed_steps + 1 if ok else 0
        self.achieved = self.achieved or self.pressed_steps >= PRESS_HOLD_STEPS
        return super()._post_action(action)

    def _check_success(self):
        return getattr(self, "achieved", False)

    def evaluate(self):
        out = super().evaluate()
        out["normal_force"] = float(-self.wrench_sensor.last[2])
        return out


class TablePressExpert(ScriptedExpert):
    """approach: descend until contact; press: target 1 cm below contact (K_z 1000 N/m = 10 N); done: lift."""

    def _reset(self, obs):
        self.point = self.env.perceived_state()["press_point"]
        self.quat = obs["tcp_pose"][3:]
        self.phase, self.z_contact, self.count = "approach", None, 0

    def _act(self, obs):
        pos = obs["tcp_pose"][:3]
        fn = -obs["wrench"][2]
        if self.phase == "approach":
            if fn > CONTACT_THRESHOLD:
                self.phase, self.z_contact = "press", pos[2]
            target = [self.point[0], self.point[1], pos[2] - 0.004]
        if self.phase == "press":
            self.count += 1
            target = [self.point[0], self.point[1], self.z_contact - PRESS_FORCE / 1000.0]
            if self.count > 2 * PRESS_HOLD_STEPS + 12:
                self.phase, self.count = "done", 0
        if self.phase == "done":
            self.count += 1
            self.done = self.count > 12
            target = [self.point[0], self.point[1], self.z_contact + 0.03]
        return np.asarray(target), self.quat, 0.0


def label_table_press(signals, geometry):
    """contact: F_n above 2 N; phase: approach before the first contact, press in contact, done after."""
    contact = (-signals["wrench"][:, 2] > CONTACT_THRESHOLD).astype(np.int64)
    first = np.argmax(contact) if contact.any() else len(contact)
    phase = np.full(len(contact), PHASES.index("approach"), dtype=np.int64)
    phase[first:] = PHASES.index("press")
    after = np.nonzero(contact)[0]
    if len(after):
        phase[after[-1] + 1:] = PHASES.index("done")
    return contact, phase


SPEC = register_task(TaskSpec(
    name="table-press",
    env="tests.tiny_task:TablePress",
    phases=(Phase("approach"), Phase("press", ("z",), force_tracking_teacher(-PRESS_FORCE)), Phase("done")),
    labeller=label_table_press,
    expert="tests.tiny_task:TablePressExpert",
    horizon=240,
    gym_id="TablePress-v0",
    description="press the gripper onto the table with 10 N",
))
