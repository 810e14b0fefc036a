"""Scripted experts of the plug-in tasks: a force-aware state machine, and blind insertion for contrast.

`PlugInExpert` sees the wrench, the TCP pose and the perceived socket pose (entrance position and yaw,
with this episode's perception error), plus its own tool's drawing (the nominal pin tip in the TCP
frame and the pin length); never the true socket pose. It approaches above the perceived socket,
descends until contact, searches a spiral under a light normal force while complying in yaw with the
measured torque, detects entry from the drop of the TCP below the surface it touched, pushes the
plug home with a capped force and holds it there. Long searches and jams trigger a retreat and a
retry around a new guess (the recovery phase).

`BlindInsertionExpert` goes straight down at the perceived pose to the perceived seated depth,
without force feedback: it shows how far perception alone gets (the tests require <= 50 %).
"""

import numpy as np

from phaforce_bench.lib.constants import CONTROL_DT
from phaforce_bench.core.expert import ScriptedExpert
from phaforce_bench.lib.geometry import (
    axis_angle_to_quat,
    quat_multiply,
    quat_slerp,
    quat_to_mat,
    tcp_down_quat,
    wrap_half_turn,
)
from robosuite_tasks.plug_in.constants import ENTRY_DEPTH, GRIP_COMMAND_WIDTH

HOVER_HEIGHT = 0.010  # pin tip above the perceived entrance before the guarded descent (m)
APPROACH_SPEED = 0.03  # m/s, free-space moves
TURN_SPEED = np.deg2rad(30.0)  # rad/s, free-space turns
DESCENT_SPEED = 0.010  # m/s, guarded descent toward the entrance
CONTACT_FZ = -2.5  # N: F_z below this = the pin touches (F_z = -F_n)
BRUSH_FORCE = 1.5  # N lateral: the pin brushed the chamfer on its way in (free-space readings ~0.3 N)
SEARCH_PRESS = 0.005  # target this far below the touched surface: ~5 N at 1000 N/m
SPIRAL_PITCH = 0.0015  # m per turn: the capture width 2 (clearance + chamfer) >= 2.5 mm, less path jitter
SPIRAL_SPEED = 0.008  # m/s along the spiral
SPIRAL_MAX_RADIUS = 0.008  # m: ~3 sigma of the perception error; beyond it, retreat and retry
DIP_DEPTH = 0.0003  # TCP this far below the surface: the pin sits in the chamfer, stop and let it settle
CATCH_FORCE = 3.0  # N lateral, twice the sliding friction at the search force: the pin caught an edge
DIP_DWELL = 24  # control steps to settle in the chamfer before resuming the spiral
PASS_DEPTH = ENTRY_DEPTH + 0.005  # m: untouched this far below the perceived entrance (+2 sigma) = in the hole
LATERAL_COMPLY = 2e-4  # m/N per step: in the chamfer, follow its push toward the hole axis
YAW_COMPLY = 0.1  # rad/(N*m) per step: rotate along the measured torque (jamming relief)
YAW_DEADBAND = 0.008  # N*m: below this the torque is sensor noise
YAW_LIMIT = np.deg2rad(10.0)  # bound of the accumulated yaw correction
INSERT_SPEED = 0.008  # m/s, target descent while inserting
INSERT_PUSH = 0.008  # target at most this far below the TCP: ~8 N, the insert force target
SEAT_STALL_STEPS = 4  # no progress over this many steps + pushing force = seated (or jammed)
SEAT_STALL_MOTION = 0.0002  # m
SEAT_FZ = -5.0  # N
SEAT_DEPTH_TOL = 0.0008  # m: a pin length (less this) below the touched top = seated
JAM_SHORTFALL = 0.003  # m: stalled more than this short of a pin length below the top = jammed
JAM_FORCE = 8.0  # N lateral (~0.3 N*m at the grasp, near its slip limit), or
JAM_TORQUE = 0.3  # N*m about the axis: a jam, retreat
RETREAT_HEIGHT = 0.010  # m above the touched surface
RETRY_YAW_STEP = np.deg2rad(2.5)  # successive retries also try the yaw guess +-2.5 deg off
RETRY_RADIUS_GROWTH = 0.003  # m: and search a wider spiral each time
HOLD_PRESS = 0.003  # m: in done, keep a light push (~3 N) so teleop jitter never unseats the plug
DONE_HOLD_STEPS = 12  # 0.5 s


def _yaw_from_cos_sin(cs):
    """Perceived yaw of the hole, wrapped to [-pi/2, pi/2) (a rectangle is 180-deg symmetric)."""
    return float(wrap_half_turn(np.arctan2(cs[1], cs[0])))


def _tcp_quat(yaw, yaw_offset_tcp=0.0):
    """TCP pointing down, turned by `yaw` about world z, then by `yaw_offset_tcp` about the TCP z axis."""
    return quat_multiply(tcp_down_quat(yaw), axis_angle_to_quat(np.array([0.0, 0.0, yaw_offset_tcp])))


class _Move:
    """A smooth (minimum-jerk) straight move of the TCP target from p0/q0 to p1/q1."""

    def __init__(self, p0, q0, p1, q1, speed):
        self.p0, self.q0, self.p1, self.q1 = np.asarray(p0), np.asarray(q0), np.asarray(p1), np.asarray(q1)
        angle = 2.0 * np.arccos(min(abs(float(np.dot(self.q0, self.q1))), 1.0))
        # Minimum jerk peaks at 1.9x the mean speed: 1.5x the nominal duration keeps the peak near `speed`.
        duration = 1.5 * max(np.linalg.norm(self.p1 - self.p0) / speed, angle / TURN_SPEED)
        self.n = max(int(np.ceil(duration / CONTROL_DT)), 6)
        self.k = 0

    def step(self):
        self.k = min(self.k + 1, self.n)
        s = self.k / self.n
        s = s * s * s * (10 - 15 * s + 6 * s * s)
        return self.p0 + s * (self.p1 - self.p0), quat_slerp(self.q0, self.q1, s)

    @property
    def finished(self):
        return self.k >= self.n


class PlugInExpert(ScriptedExpert):
    """Force-aware plug-in state machine; `phase` is one of approach, search, recovery, insert, done.

    Internal states (`state`) and the phase each reports: move (approach), descend (approach, or
    recovery after a retreat; insert once the pin went untouched well past the perceived entrance),
    search, insert, retreat and recentre (recovery), done.
    """

    spiral_max_radius = SPIRAL_MAX_RADIUS  # a class knob: tests shrink it to provoke a recovery

    def _reset(self, obs):
        env = self.env
        per = env.perceived_state()
        self.socket_pos = np.asarray(per["socket_pos"], dtype=np.float64)  # perceived entrance centre
        self.socket_yaw = _yaw_from_cos_sin(per["socket_yaw"])
        self.tip_z = float(env.pin_tip_tcp_nominal[2])  # the tool's drawing: pin tip below the TCP
        self.pin_length = float(env.pin_length)
        self.yaw_guess = 0.0  # retry offset of the yaw about the perceived one
        self.yaw_offset = 0.0  # accumulated yaw compliance about the TCP z axis
        self.retries = 0
        self.surface_z, self.surface_known = None, False
        self.phase, self.state = "approach", "move"
        pos, quat = obs["tcp_pose"][:3], obs["tcp_pose"][3:]
        self.move = _Move(pos, quat, self._hover_pos(self.socket_pos[:2]), self._quat(), APPROACH_SPEED)
        self.target = None

    # ------------------------------------------------------------------ helpers
    def _hover_pos(self, xy):
        return np.array([xy[0], xy[1], self.socket_pos[2] + self.tip_z + HOVER_HEIGHT])

    def _quat(self):
        return _tcp_quat(self.socket_yaw + self.yaw_guess, self.yaw_offset)

    def _world_xy(self, f_tcp_xy):
        """A TCP-frame lateral force as a world x-y vector."""
        return (self._tcp_rot[:, :2] @ f_tcp_xy)[:2]

    def _comply_yaw(self, wrench):
        """Rotate along the measured torque about the tool axis (the search/insert teachers' yaw channel)."""
        tau_z = wrench[5]
        if abs(tau_z) > YAW_DEADBAND:
            step = YAW_COMPLY * (tau_z - np.sign(tau_z) * YAW_DEADBAND)
            self.yaw_offset = float(np.clip(self.yaw_offset + step, -YAW_LIMIT, YAW_LIMIT))

    # ------------------------------------------------------------ transitions
    def _begin_search(self, tcp, surface_known=True):
        self.phase, self.state = "search", "search"
        self.surface_z = tcp[2]  # TCP height with the pin tip on the socket top
        # A lateral brush is the chamfer or a wall, not the top: then no reference height for the seat.
        self.surface_known = surface_known
        self.centre = tcp[:2].copy()
        self.theta = 0.0
        self.target = np.array([tcp[0], tcp[1], tcp[2] - SEARCH_PRESS])
        self.dwell = 0

    def _begin_insert(self, tcp):
        self.phase, self.state = "insert", "insert"
        self.target = np.array([tcp[0], tcp[1], min(self.target[2], tcp[2])])
        self.z_hist = [tcp[2]]

    def _begin_recovery(self, tcp):
        self.phase, self.state = "recovery", "retreat"
        self.retries += 1
        # Retreat straight up; then retry around the perceived socket with another yaw guess: the
        # hole was not within the spiral, or the pin jammed.
        top = self.surface_z if self.surface_z is not None else self.socket_pos[2] + self.tip_z
        up = np.array([tcp[0], tcp[1], max(top, tcp[2]) + RETREAT_HEIGHT])
        # Start from where the pin is, not from the pressing target: the press is released at once.
        self.move = _Move(tcp, self._quat(), up, self._quat(), APPROACH_SPEED)
        k = self.retries
        self.next_yaw_guess = RETRY_YAW_STEP * ((k + 1) // 2) * (1 if k % 2 else -1)

    def _begin_done(self, tcp):
        self.phase, self.state = "done", "done"
        self.hold = np.array([tcp[0], tcp[1], tcp[2] - HOLD_PRESS])
        self.hold_steps = 0

    # -------------------------------------------------------------------- act
    def _act(self, obs):
        wrench = np.asarray(obs["wrench"], dtype=np.float64)
        tcp = np.asarray(obs["tcp_pose"][:3], dtype=np.float64)
        self._tcp_rot = quat_to_mat(obs["tcp_pose"][3:])
        pos, quat = getattr(self, f"_act_{self.state}")(wrench, tcp)
        return pos, quat, GRIP_COMMAND_WIDTH

    def _act_move(self, wrench, tcp):
        pos, quat = self.move.step()
        if self.move.finished:
            self.state, self.target = "descend", pos.copy()
        return pos, quat

    def _act_descend(self, wrench, tcp):
        """Guarded descent: down until the pin touches the socket top (or the seat, if it went straight in)."""
        if wrench[2] < CONTACT_FZ or np.linalg.norm(wrench[:2]) > BRUSH_FORCE:
            if tcp[2] - self.tip_z < self.socket_pos[2] - 0.5 * self.pin_length:
                # Touched half a pin length below the perceived entrance: the pin is in the hole.
                self.surface_z, self.surface_known = None, False
                self._begin_insert(tcp)
                return self._act_insert(wrench, tcp)
            self._begin_search(tcp, surface_known=wrench[2] < CONTACT_FZ)
            return self._act_search(wrench, tcp)
        if tcp[2] - self.tip_z < self.socket_pos[2] - PASS_DEPTH:
            self.phase = "insert"  # untouched this far below the perceived top: the pin is going in
        self.target[2] -= DESCENT_SPEED * CONTROL_DT
        return self.target.copy(), self._quat()

    def _act_search(self, wrench, tcp):
        if wrench[2] < 0.5 * CONTACT_FZ and tcp[2] > self.surface_z:
            self.surface_z, self.surface_known = tcp[2], True  # the highest touching height is the top
        drop = self.surface_z - tcp[2]
        if drop > ENTRY_DEPTH:
            self._begin_insert(tcp)
            return self._act_insert(wrench, tcp)
        if np.linalg.norm(wrench[:2]) > JAM_FORCE or abs(wrench[5]) > JAM_TORQUE:
            self._begin_recovery(tcp)
            return self._act_retreat(wrench, tcp)
        self._comply_yaw(wrench)
        # In the chamfer (the TCP dipped) or caught on the hole's edge (a lateral load well above the
        # sliding friction): stop, and follow the lateral push, toward the hole axis.
        settling = drop > DIP_DEPTH or np.linalg.norm(wrench[:2]) > CATCH_FORCE
        if settling and self.dwell < DIP_DWELL:
            if self.dwell == 0:
                self.target[:2] = tcp[:2]
            self.dwell += 1
            self.target[:2] += LATERAL_COMPLY * self._world_xy(wrench[:2])
        else:
            if not settling:
                self.dwell = 0
            # Archimedean spiral r = b theta around the first touch, at a constant path speed.
            b = SPIRAL_PITCH / (2.0 * np.pi)
            self.theta += SPIRAL_SPEED * CONTROL_DT / np.hypot(b * self.theta, 2.0 * b)
            r = b * self.theta
            if r > self.spiral_max_radius + RETRY_RADIUS_GROWTH * self.retries:
                self._begin_recovery(tcp)
                return self._act_retreat(wrench, tcp)
            self.target[:2] = self.centre + r * np.array([np.cos(self.theta), np.sin(self.theta)])
        self.target[2] = self.surface_z - SEARCH_PRESS
        return self.target.copy(), self._quat()

    def _act_insert(self, wrench, tcp):
        self.z_hist.append(tcp[2])
        self._comply_yaw(wrench)
        depth = self.surface_z - tcp[2] if self.surface_known else None
        if depth is not None and depth >= self.pin_length - SEAT_DEPTH_TOL:
            self._begin_done(tcp)
            return self._act_done(wrench, tcp)
        # Descend at a bounded speed, never more than INSERT_PUSH ahead (a capped pushing force);
        # once the pin stops, push with the full force at once (seated, or to free a sticking pin).
        self.target[2] = max(self.target[2] - INSERT_SPEED * CONTROL_DT, tcp[2] - INSERT_PUSH)
        if len(self.z_hist) > 2 and self.z_hist[-3] - tcp[2] < SEAT_STALL_MOTION:
            self.target[2] = tcp[2] - INSERT_PUSH
        if len(self.z_hist) > SEAT_STALL_STEPS and wrench[2] < SEAT_FZ:
            if self.z_hist[-SEAT_STALL_STEPS - 1] - tcp[2] < SEAT_STALL_MOTION:
                # Stalled under the pushing force: seated, unless far short of a pin length below
                # the touched top (then jammed).
                if depth is None or depth >= self.pin_length - JAM_SHORTFALL:
                    self._begin_done(tcp)
                    return self._act_done(wrench, tcp)
                self._begin_recovery(tcp)
                return self._act_retreat(wrench, tcp)
        return self.target.copy(), self._quat()

    def _act_retreat(self, wrench, tcp):
        pos, quat = self.move.step()
        if self.move.finished:
            # Re-centre above the perceived socket with the next yaw guess, then descend again.
            self.yaw_guess, self.yaw_offset = self.next_yaw_guess, 0.0
            p1 = np.array([self.socket_pos[0], self.socket_pos[1], pos[2]])
            self.move = _Move(pos, quat, p1, self._quat(), APPROACH_SPEED)
            self.state = "recentre"
        return pos, quat

    # Re-centring after a retreat is the same free-space move to a new guess, then a guarded descent;
    # it keeps its own state name so the expert reports the recovery phase while it runs.
    _act_recentre = _act_move

    def _act_done(self, wrench, tcp):
        self.hold_steps += 1
        if self.hold_steps >= DONE_HOLD_STEPS:
            self.done = True
        return self.hold.copy(), self._quat()


class BlindInsertionExpert(ScriptedExpert):
    """Straight down at the perceived socket pose to the perceived seated depth, no force feedback."""

    OVERPUSH = 0.002  # m past the perceived seat, as an operator would press a little

    def _reset(self, obs):
        env = self.env
        per = env.perceived_state()
        self.socket_pos = np.asarray(per["socket_pos"], dtype=np.float64)
        yaw = _yaw_from_cos_sin(per["socket_yaw"])
        self.quat = _tcp_quat(yaw)
        tip_z = float(env.pin_tip_tcp_nominal[2])
        self.entrance_tcp_z = self.socket_pos[2] + tip_z
        hover = np.array([self.socket_pos[0], self.socket_pos[1], self.entrance_tcp_z + HOVER_HEIGHT])
        self.seat = np.array([hover[0], hover[1], self.entrance_tcp_z - env.pin_length - self.OVERPUSH])
        self.move = _Move(obs["tcp_pose"][:3], obs["tcp_pose"][3:], hover, self.quat, APPROACH_SPEED)
        self.target = None
        self.hold_steps = 0
        self.phase = "approach"

    def _act(self, obs):
        if not self.move.finished:
            pos, quat = self.move.step()
            return pos, quat, GRIP_COMMAND_WIDTH
        if self.target is None:
            self.target = self.move.p1.copy()
        self.target[2] = max(self.target[2] - DESCENT_SPEED * CONTROL_DT, self.seat[2])
        if self.target[2] < self.entrance_tcp_z - ENTRY_DEPTH:
            self.phase = "insert"
        if self.target[2] <= self.seat[2]:
            self.phase = "done"
            self.hold_steps += 1
            if self.hold_steps >= 2 * DONE_HOLD_STEPS:  # 1 s for the arm to settle on the target
                self.done = True
        return self.target.copy(), self.quat, GRIP_COMMAND_WIDTH
