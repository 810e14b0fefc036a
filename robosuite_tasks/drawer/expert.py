"""Scripted, force-aware expert of DrawerOpening.

pick: move to a pre-grasp pose in front of the perceived handle (gripper horizontal, TCP z along
the perceived drawer axis, into the front), move in, close the gripper. unlock: pull slowly along
the perceived axis, yielding laterally, until the TCP has moved past the detent (the drawer
breaks free). pull: pull along the perceived axis to the success opening plus a margin, yielding
along x, y, roll and pitch. done: hold; `done` is set after HOLD_STEPS.

Compliance is the task's own physical prior: the current phase's teacher (the declaration's, built
from the same corrective subspace: delta_xi* = alpha w on the phase's channels) is integrated with
phaforce_bench.core.fast's ResidualIntegrator and composed onto the nominal pose, exactly as the Fast
corrector's output would be. `compliant=False` gives the stiff expert of the validity check: the
same plan with no correction, pulling straight along the perceived axis.
"""

import numpy as np

from phaforce_bench.lib.constants import CONTROL_DT
from phaforce_bench.core.expert import ScriptedExpert
from phaforce_bench.core.fast import ResidualIntegrator
from phaforce_bench.lib.geometry import quat_conjugate, quat_multiply, quat_slerp, quat_to_axis_angle
from phaforce_bench.lib.spec import comply_teacher
from robosuite_tasks.drawer.constants import (
    CLOSED_TOL,
    DETENT_TRAVEL,
    HANDLE_WIDTH,
    OPEN_WIDTH,
    PULL_SUBSPACE,
    UNLOCK_SUBSPACE,
)
from robosuite_tasks.drawer.grasp import grasp_quat

APPROACH_DISTANCE = 0.07  # pre-grasp: this far in front of the handle along the opening direction
GRASP_DEPTH = 0.008  # TCP this far past the bar centre: the bar sits mid-pad (pads span -21..+5 mm)
MOVE_SPEED = 0.12  # m/s in free space
TURN_SPEED = 0.8  # rad/s in free space
INSERT_SPEED = 0.04  # m/s moving onto the bar
REACHED_TOL = 0.004  # m: TCP within this of a waypoint
CLOSE_SPEED = 0.04  # m/s of commanded width: the first pad meets the bar softly, not with a lateral slap
CLOSE_TIMEOUT = 36  # control steps waiting for the fingers once the command reached 0
UNLOCK_SPEED = 0.02  # m/s: the pull force ramps at ~K * v = 20 N/s until the detent breaks
BREAK_LEAD = 0.005  # m: nominal lead over the TCP kept when the detent breaks
PULL_SPEED = 0.05  # m/s along the perceived axis once free
PULL_MARGIN = 0.025  # m beyond the success opening
DONE_MARGIN = 0.01  # m beyond the success opening: then hold
GIVE_UP_STEPS = 72  # control steps at the final target without reaching it (a jammed drawer)
HOLD_STEPS = 12  # ~0.5 s of holding before `done`


def _toward(current, goal, max_step):
    delta = goal - current
    n = np.linalg.norm(delta)
    return goal.copy() if n <= max_step else current + delta * (max_step / n)


def _turn_toward(current, goal, max_angle):
    angle = np.linalg.norm(quat_to_axis_angle(quat_multiply(goal, quat_conjugate(current))))
    return goal.copy() if angle <= max_angle else quat_slerp(current, goal, max_angle / angle)


class DrawerExpert(ScriptedExpert):
    """State machine over the task's phases: pick, unlock, pull, done.

    Reads only the observations, `env.perceived_state()` (handle position, cabinet yaw) and the task's
    declared `env.success_opening`; the detent travel and the bar width are the cabinet's published
    design figures (DETENT_TRAVEL, HANDLE_WIDTH), never this episode's hidden friction or pose.

    Args:
        env: a DrawerOpening env.
        rng: numpy Generator (teleop noise).
        teleop_noise: OU jitter on the commanded pose (on by default).
        compliant: integrate the phase teacher (True) or pull stiffly along the perceived axis (False).
    """

    def __init__(self, env, rng, teleop_noise=True, compliant=True):
        super().__init__(env, rng, teleop_noise=teleop_noise)
        self.compliant = compliant
        # delta_xi*_{t,k} of the force-critical phases, as the declaration (spec.py) builds them.
        self.teachers = {"unlock": comply_teacher(UNLOCK_SUBSPACE), "pull": comply_teacher(PULL_SUBSPACE)}
        self.integrator = ResidualIntegrator()

    def _reset(self, obs):
        seen = self.env.perceived_state()
        yaw = float(np.arctan2(seen["cabinet_yaw"][1], seen["cabinet_yaw"][0]))
        self.axis = -np.array([np.cos(yaw), np.sin(yaw), 0.0])  # perceived opening direction
        self.quat = grasp_quat(yaw)
        handle = np.asarray(seen["handle_pos"], dtype=np.float64)
        self.pregrasp = handle + APPROACH_DISTANCE * self.axis
        self.grasp = handle - GRASP_DEPTH * self.axis
        self.nominal_pos = np.asarray(obs["tcp_pose"][:3], dtype=np.float64).copy()
        self.nominal_quat = np.asarray(obs["tcp_pose"][3:7], dtype=np.float64).copy()
        self.integrator.reset()
        self.phase, self.stage = "pick", "approach"
        self.width = OPEN_WIDTH
        self.s_ref = 0.0  # nominal displacement along the perceived axis since the grasp
        self.grasp_tcp = None
        self.stage_steps = 0
        self.hold_steps = 0

    def displacement(self, obs):
        """TCP displacement along the perceived opening direction since the gripper closed (m)."""
        return float((np.asarray(obs["tcp_pose"][:3]) - self.grasp_tcp) @ self.axis)

    def _set_stage(self, phase, stage):
        self.phase, self.stage, self.stage_steps = phase, stage, 0

    def _act(self, obs):
        tcp = np.asarray(obs["tcp_pose"][:3], dtype=np.float64)
        width = float(obs["gripper_width"][0])
        self.stage_steps += 1
        success = self.env.success_opening
        if self.stage not in ("approach", "insert"):
            self.width = max(self.width - CLOSE_SPEED * CONTROL_DT, 0.0)  # close, and keep closing: a firm grip
        if self.stage == "approach":
            self.nominal_pos = _toward(self.nominal_pos, self.pregrasp, MOVE_SPEED * CONTROL_DT)
            self.nominal_quat = _turn_toward(self.nominal_quat, self.quat, TURN_SPEED * CONTROL_DT)
            if np.allclose(self.nominal_pos, self.pregrasp) and np.linalg.norm(tcp - self.pregrasp) < REACHED_TOL:
                self._set_stage("pick", "insert")
        elif self.stage == "insert":
            self.nominal_pos = _toward(self.nominal_pos, self.grasp, INSERT_SPEED * CONTROL_DT)
            if np.allclose(self.nominal_pos, self.grasp) and np.linalg.norm(tcp - self.grasp) < REACHED_TOL:
                self._set_stage("pick", "close")
        elif self.stage == "close":
            timeout = self.stage_steps > CLOSE_TIMEOUT + OPEN_WIDTH / CLOSE_SPEED / CONTROL_DT
            if width <= HANDLE_WIDTH + CLOSED_TOL or timeout:
                self.grasp_tcp = tcp.copy()
                self._set_stage("unlock", "unlock")
        elif self.stage == "unlock":
            self.s_ref += UNLOCK_SPEED * CONTROL_DT
            if self.displacement(obs) > DETENT_TRAVEL:
                # The detent gave: ease off the stretched pull so the drawer does not lurch after it.
                self.s_ref = min(self.s_ref, self.displacement(obs) + BREAK_LEAD)
                self._set_stage("pull", "pull")
        elif self.stage == "pull":
            final = success + PULL_MARGIN
            self.s_ref = min(self.s_ref + PULL_SPEED * CONTROL_DT, final)
            stalled = self.s_ref >= final and self.stage_steps > GIVE_UP_STEPS + (final / PULL_SPEED) / CONTROL_DT
            if self.displacement(obs) >= success + DONE_MARGIN or stalled:
                self._set_stage("done", "hold")
        elif self.stage == "hold":
            self.hold_steps += 1
            self.done = self.hold_steps >= HOLD_STEPS
        if self.phase in ("unlock", "pull"):
            self.nominal_pos = self.grasp + self.s_ref * self.axis
            if self.compliant:
                self.integrator.update(self.teachers[self.phase](obs["wrench"]))  # delta_xi*, the phase's prior
        slow = np.concatenate((self.nominal_pos, self.nominal_quat, [self.width]))
        action = self.integrator.compose(slow)
        return action[:3], action[3:7], self.width
