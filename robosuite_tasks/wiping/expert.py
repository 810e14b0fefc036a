"""Scripted, force-aware wiping expert: pick the sponge top-down, bring it onto the board, wipe a zig-zag
over the marked region while regulating the normal force from the wrench, lift off.

It sees only the observations (wrench, TCP pose, gripper width) and `env.perceived_state()` (the noisy
sponge and board poses), plus the sponge's nominal dimensions (its object model, not a per-episode
quantity). Phases: pick, approach, wiping, done.
"""

import numpy as np

from phaforce_bench.lib.constants import CONTROL_FREQ
from phaforce_bench.core.expert import ScriptedExpert
from phaforce_bench.lib.geometry import tcp_down_quat
from robosuite_tasks.wiping.constants import (
    CLOSED_WIDTH,
    LIFT_HEIGHT,
    MARKER_REGION_HALF_SIZE,
    OPEN_WIDTH,
    SPONGE_HALF_SIZE,
)

GRASP_ABOVE_CENTER = 0.009  # m: the pads hold the sponge's top half; ~18 mm of sponge below the fingertips
PROTRUSION = SPONGE_HALF_SIZE[2] + GRASP_ABOVE_CENTER  # sponge bottom below the TCP when held
HOVER = 0.10  # m above the sponge's resting centre before descending on it
TRANSIT_CLEARANCE = 0.05  # m between the sponge's bottom and the board when moving over it
PROBE_START = 0.01  # m above the expected contact: the slow probing descent starts here

TRANSIT_SPEED = 0.15  # m/s
DESCENT_SPEED = 0.05  # m/s
PROBE_SPEED = 0.01  # m/s: ~0.4 N of extra force per control step at K_z = 1000 N/m
WIPE_SPEED = 0.04  # m/s along the zig-zag
LIFT_SPEED = 0.08  # m/s
RELEASE_SPEED = 0.10  # m/s: the release after the last stroke breaks contact within a few steps
YAW_RATE = np.deg2rad(60.0)  # rad/s
SETTLE_TOL = 0.002  # m: the TCP within this of the goal ends a move
CLOSE_STEPS = 12  # 0.5 s for the fingers to close on the sponge
DONE_STEPS = 12  # 0.5 s held in `done` before the expert reports done

CONTACT_FORCE = 3.0  # N of -F_z: the probing descent has reached the board
RELEASE_FORCE = 1.0  # N of -F_z: the lift-off has broken contact
# N: each stroke's normal force, drawn uniformly per stroke (mean 19 N; the paper's demos average 18.7 N). A
# teleoperator's force wanders; one that never did would leave Fast's teacher alpha_z (F_z* - F_z) a constant on
# every demonstration frame (at 19 +- 1.5 N it is -0.35 mm per step), and nothing to learn its dependence on the
# wrench from. The spread also matches the paper's DP on Wipe-ID (over-pressure > 25 N 21.5 % of the time).
FORCE_TARGET_RANGE = (10.0, 28.0)
FORCE_GAIN = 0.3  # fraction of the force error corrected per step (integral force control on z)
PRESS_STEPS = 12  # 0.5 s to build up the wiping force before the first stroke
# Zig-zag in the board frame: three lanes along board y, 5 cm apart; each lane's 8 cm swath overlaps the next.
LANES_X = (-0.05, 0.0, 0.05)
STROKE_Y = MARKER_REGION_HALF_SIZE[1] - 0.015  # sponge centre travel +-4.5 cm covers the 12 cm region


def _angle(cos_sin):
    return float(np.arctan2(cos_sin[1], cos_sin[0]))


class WipingExpert(ScriptedExpert):
    """State machine over the phases pick -> approach -> wiping -> done (see the module docstring)."""

    def _reset(self, obs):
        self.phase = "pick"
        self.stage = "above_sponge"
        self.cmd = np.array(obs["tcp_pose"][:3], dtype=np.float64)  # commanded TCP position (before noise)
        self.yaw = 0.0
        self.width = OPEN_WIDTH
        self.count = 0
        self.k_z = float(self.env.gains.stiffness_array[2])  # the arm's own z stiffness: force error -> depth
        perceived = self.env.perceived_state()
        self.sponge_pos = np.array(perceived["sponge_pos"])
        self.sponge_yaw = _angle(perceived["sponge_yaw"])
        self._board(perceived)

    def _board(self, perceived):
        self.board_pos = np.array((*perceived["board_xy"], *perceived["board_height"]))
        self.board_yaw = _angle(perceived["board_yaw"])
        c, s = np.cos(self.board_yaw), np.sin(self.board_yaw)
        self.board_rot = np.array([[c, -s], [s, c]])
        # The zig-zag's waypoints in the world (x, y): lanes alternate direction.
        points = []
        for k, x in enumerate(LANES_X):
            ys = (-STROKE_Y, STROKE_Y) if k % 2 == 0 else (STROKE_Y, -STROKE_Y)
            points += [(x, ys[0]), (x, ys[1])]
        self.waypoints = [self.board_pos[:2] + self.board_rot @ np.array(p) for p in points]
        self.contact_z = self.board_pos[2] + PROTRUSION  # TCP height at which the sponge should touch

    # ----------------------------------------------------------- primitives
    def _move(self, goal, speed):
        """Advance the commanded position toward `goal` at `speed`; True once commanded and reached."""
        step = np.asarray(goal, dtype=np.float64) - self.cmd
        dist = np.linalg.norm(step)
        max_step = speed / CONTROL_FREQ
        self.cmd = self.cmd + (step if dist <= max_step else step * max_step / dist)
        return dist <= max_step

    def _turn(self, goal_yaw):
        err = (goal_yaw - self.yaw + np.pi) % (2 * np.pi) - np.pi
        self.yaw += float(np.clip(err, -YAW_RATE / CONTROL_FREQ, YAW_RATE / CONTROL_FREQ))
        return abs(err) < 1e-3

    def _reached(self, obs, goal):
        return np.linalg.norm(np.asarray(obs["tcp_pose"][:3]) - goal) < SETTLE_TOL

    def _regulate_force(self, obs):
        """Integral force control: deepen the target while under-pressing, withdraw while over-pressing."""
        normal_force = -float(obs["wrench"][2])  # F_n = -F_z
        self.cmd[2] -= FORCE_GAIN * (self.force_target - normal_force) / self.k_z
        return normal_force

    def _draw_force_target(self):
        self.force_target = float(self.rng.uniform(*FORCE_TARGET_RANGE))

    # -------------------------------------------------------------- machine
    def _act(self, obs):
        tcp = np.asarray(obs["tcp_pose"][:3])
        stage = self.stage
        if stage == "above_sponge":
            goal = np.array((*self.sponge_pos[:2], self.sponge_pos[2] + HOVER))
            moved = self._move(goal, TRANSIT_SPEED)
            turned = self._turn(self.sponge_yaw)
            if moved and turned and self._reached(obs, goal):
                self.stage = "descend_sponge"
        elif stage == "descend_sponge":
            # The pose estimate follows the sponge; re-read it right above, where it is seen best.
            self.sponge_pos = np.array(self.env.perceived_state()["sponge_pos"])
            goal = np.array((*self.sponge_pos[:2], self.sponge_pos[2] + GRASP_ABOVE_CENTER))
            if self._move(goal, DESCENT_SPEED) and self._reached(obs, goal):
                self.stage, self.count = "close", 0
                self.rest_z = self.sponge_pos[2]
        elif stage == "close":
            self.width = CLOSED_WIDTH
            self.count += 1
            if self.count >= CLOSE_STEPS:
                self.stage = "lift"
        elif stage == "lift":
            goal = np.array((*self.cmd[:2], self.rest_z + HOVER))
            self._move(goal, LIFT_SPEED)
            if tcp[2] >= self.rest_z + LIFT_HEIGHT:
                self.phase, self.stage = "approach", "transit"
        elif stage == "transit":
            goal = np.array((*self.waypoints[0], self.contact_z + TRANSIT_CLEARANCE))
            moved = self._move(goal, TRANSIT_SPEED)
            turned = self._turn(self.board_yaw)
            if moved and turned and self._reached(obs, goal):
                self.stage = "descend_board"
        elif stage == "descend_board":
            goal = np.array((*self.waypoints[0], self.contact_z + PROBE_START))
            if self._move(goal, DESCENT_SPEED) or -obs["wrench"][2] > CONTACT_FORCE:
                self.stage = "probe"
        elif stage == "probe":
            if -obs["wrench"][2] > CONTACT_FORCE:
                self.phase, self.stage, self.count = "wiping", "press", 0
                self._draw_force_target()
            else:
                self.cmd[2] -= PROBE_SPEED / CONTROL_FREQ
        elif stage == "press":
            self._regulate_force(obs)
            self.count += 1
            if self.count >= PRESS_STEPS:
                self.stage, self.target = "stroke", 1
        elif stage == "stroke":
            self._regulate_force(obs)
            goal = np.array((*self.waypoints[self.target], self.cmd[2]))
            if self._move(goal, WIPE_SPEED):
                self.target += 1
                self._draw_force_target()
                if self.target == len(self.waypoints):
                    self.stage = "release"
        elif stage == "release":
            self.cmd[2] += RELEASE_SPEED / CONTROL_FREQ
            if -obs["wrench"][2] < RELEASE_FORCE:
                self.phase, self.stage, self.count = "done", "retreat", 0
        elif stage == "retreat":
            self._move(np.array((*self.cmd[:2], self.contact_z + TRANSIT_CLEARANCE)), LIFT_SPEED)
            self.count += 1
            if self.count >= DONE_STEPS:
                self.done = True
        return self.cmd.copy(), tcp_down_quat(self.yaw), self.width
