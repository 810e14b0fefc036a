"""A trivially easy synthetic task for the learning pipeline's honesty check: reach a goal point.

No contact and no force: the TCP starts 15 cm above the table and must end within 1.5 cm of a goal
point drawn +-3 cm per axis around it (the goal is in the perceived object state; a goal-blind
policy ends ~3 cm away on average). A policy that learned
anything from the demonstrations solves it; one that did not (random chunks, a broken normaliser or
action conversion) does not.
"""

from collections import OrderedDict

import numpy as np

from phaforce_bench.core.expert import ScriptedExpert
from phaforce_bench.core.registry import register_task
from phaforce_bench.lib.spec import Phase, TaskSpec
from robosuite_tasks.contact_env import ContactRichEnv

REACH_TOLERANCE = 0.015  # m, success radius around the goal
START = np.array([0.15, 0.0, 0.15])  # m above the table top
GOAL_RANGE = 0.03  # m, per axis
SPEED = 0.004  # m per control step of the expert's commanded point (0.1 m/s)


class TableReach(ContactRichEnv):
    """Move the TCP to a goal point in free space. Success: within 1.5 cm of it (at the episode's end)."""

    def _reset_task(self):
        self.start = START + [0.0, 0.0, self.table_offset[2]]
        self.goal = self.start + self.rng.uniform(-GOAL_RANGE, GOAL_RANGE, 3)
        self.pos_error, _ = self.perception_error()
        self.set_arm_to_tcp_pose(self.start, [1.0, 0.0, 0.0, 0.0])

    def _perceived_object_state(self):
        return OrderedDict(goal=self.goal + self.pos_error)

    def task_geometry(self):
        return {**super().task_geometry(), "goal": self.goal.tolist()}

    def goal_distance(self):
        return float(np.linalg.norm(self.tcp_pose()[0] - self.goal))

    def _check_success(self):
        return hasattr(self, "goal") and self.goal_distance() < REACH_TOLERANCE

    def evaluate(self):
        out = super().evaluate()
        out["goal_distance"] = self.goal_distance()
        return out


class TableReachExpert(ScriptedExpert):
    """Commands a point moving from the start to the perceived goal at SPEED per step, then holds it."""

    def _reset(self, obs):
        self.start, self.quat = obs["tcp_pose"][:3], obs["tcp_pose"][3:]
        self.goal = self.env.perceived_state()["goal"]
        self.phase = "reach"

    def _act(self, obs):
        d = self.goal - self.start
        s = min(1.0, self.t * SPEED / max(np.linalg.norm(d), 1e-9))
        return self.start + s * d, self.quat, 0.0


SPEC = register_task(TaskSpec(
    name="table-reach",
    env="tests.reach_task:TableReach",
    phases=(Phase("reach"),),
    labeller=lambda signals, geometry: (np.zeros(len(signals["wrench"]), np.int64),) * 2,
    expert=lambda env, rng: TableReachExpert(env, rng, teleop_noise=False),
    horizon=60,
    gym_id="TableReach-v0",
    description="reach a goal point in free space (a test task)",
))
