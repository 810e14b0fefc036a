"""Plug-in tasks: ChargerPlugIn and USBPlugIn (paper Sec. IV-B, tasks (i) and (ii)).

A grasped plug with a rectangular pin is inserted into a socket fixed on the table. Both tasks share
one scene (`PlugInEnv`) and differ in the pin's cross-section, its length and the clearance: the
USB pin is thinner and fits tighter, so small planar or yaw misalignments block it.

Phases (paper Table I): approach, search (planar hole alignment; corrective subspace x, y, yaw),
recovery (retreat and retry; no subspace), insert (advance to the seat; z, yaw) and done.
This module holds the env classes, their TaskSpecs ("charger", "usb") and the labeller that
derives contact and phase labels from recorded wrench and TCP pose alone.
"""

from collections import OrderedDict
from dataclasses import replace

import numpy as np
from robosuite.models.objects import CompositeObject

from phaforce_bench.geometry import axis_angle_to_quat, quat_multiply, quat_to_mat
from phaforce_bench.registry import register_task
from phaforce_bench.spec import Phase, TaskSpec, comply_teacher, force_tracking_teacher
from robosuite_tasks.contact_env import ContactRichEnv

# ---------------------------------------------------------------- geometry (metres, radians)
# Plug, in its own frame = the TCP frame when held nominally (z along the tool axis, pointing down;
# fingers close along y). The body is a little wider (x) than the 22 mm pads and as thick (y) as the
# grip; it reaches 20 mm below the TCP, 14 mm past the finger tips, so fingers never touch the socket.
PLUG_BODY_HALF = (0.016, 0.009, 0.016)
PLUG_BODY_CENTER_Z = 0.004  # body spans z = -12 mm .. +20 mm about the TCP
PLUG_BODY_BOTTOM_Z = PLUG_BODY_CENTER_Z + PLUG_BODY_HALF[2]  # the shoulder that seats on the socket top
PLUG_BODY_DENSITY = 1200.0  # kg/m^3, plastic
PIN_DENSITY = 8500.0  # kg/m^3, brass
# Socket, in its own frame: origin on the table top below the hole centre, z up, hole long side along x.
SOCKET_HALF = (0.026, 0.020)  # outer half-size in x, y
SOCKET_HEIGHT = 0.030  # entrance plane above the table top
HOLE_EXTRA_DEPTH = 0.002  # the hole is this much deeper than the pin: the plug seats on its shoulder
CHAMFER = 0.001  # 45 deg bevel at the entrance, per side
CHAMFER_THICKNESS = 0.002  # of the thin rotated boxes that form the bevel
# Episode randomisation.
SOCKET_NOMINAL_XY = (0.10, 0.0)
SOCKET_XY_RANGE = 0.04  # socket x, y uniform within +- this of the nominal point
SOCKET_YAW_RANGE = np.deg2rad(15.0)
START_XY_RANGE = 0.01  # TCP start xy offset from the socket, uniform +-
START_TIP_HEIGHT = (0.03, 0.045)  # pin tip above the entrance at the start, uniform
START_YAW_RANGE = np.deg2rad(5.0)
IN_HAND_POS_RANGE = 0.001  # plug offset in the grip along TCP x and z, uniform +-
IN_HAND_ANGLE_RANGE = np.deg2rad(1.0)  # about TCP z (yaw) and about the grip axis TCP y
GRIP_COMMAND_WIDTH = 0.0  # closed command: the finger actuator squeezes with kp * half-width (~13.5 N)
# Contact model of the pin, plug body and socket: stiff (time constant 5 ms = 2.4 physics steps,
# the safe minimum at 1/480 s) and hard (impedance 0.99-0.999) so the pin penetrates a wall by
# ~0.1 mm at 18 N, well under the USB clearance (with d0 = 0.95 a 4-deg-off USB pin squeezed in);
# low plastic-on-plastic friction.
CONTACT_SOLREF = (0.005, 1.0)
CONTACT_SOLIMP = (0.99, 0.999, 0.0005, 0.5, 2.0)
PIN_FRICTION = (0.3, 0.005, 0.0001)
SOCKET_FRICTION = (0.3, 0.005, 0.0001)
PLUG_BODY_FRICTION = (0.8, 0.01, 0.0001)
# MuJoCo's soft friction lets a grasp creep under any sustained load (8 deg in 2 s at 0.05 N*m);
# the no-slip pass makes static friction hold (0.02 deg) until the Coulomb limit (~0.35 N*m).
NOSLIP_ITERATIONS = 10
# Success: seated to within this depth of full and with the pin axis within this angle of the socket's.
SUCCESS_DEPTH_TOL = 0.001
SUCCESS_AXIS_TOL_DEG = 3.0
# F_z* of the insert teacher (N, F_z = -F_n): keep pushing the plug home with 8 N, above the pin's
# sliding friction in the hole (~1-2 N) and well under what makes the grasp slip (~17 N on a rim).
INSERT_FZ_TARGET = -8.0
ENTRY_DEPTH = 0.002  # pin tip this far below the entrance = entered the hole (labeller, expert)
WALL_TOLERANCE = 5e-4  # m: 5x the deepest contact penetration seen; past it the pin is inside a wall

HORIZON = 720  # control steps (30 s): a search out to the full spiral radius plus a retry fits

PHASE_NAMES = ("approach", "search", "recovery", "insert", "done")


def _quat_wxyz(q_xyzw):
    return np.asarray(q_xyzw)[[3, 0, 1, 2]]


def yaw_quat(yaw):
    """World-frame rotation about +z by `yaw`: (4,) xyzw."""
    return np.array([0.0, 0.0, np.sin(yaw / 2.0), np.cos(yaw / 2.0)])


def tcp_quat_for_yaw(yaw):
    """TCP orientation pointing down (home) turned by `yaw` about world z: Rz(yaw) Rx(pi), (4,) xyzw."""
    return np.array([np.cos(yaw / 2.0), np.sin(yaw / 2.0), 0.0, 0.0])


def _checked(name, value, lo, hi, what):
    """`value` as a float in [lo, hi], or a ValueError that names the argument and the expected range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if not (np.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name}={value!r}: expected {what} in [{lo:g}, {hi:g}]")
    return v


def wrap_half_turn(angle):
    """An angle of a 180-deg-symmetric rectangle, wrapped to [-pi/2, pi/2)."""
    return (np.asarray(angle) + np.pi / 2.0) % np.pi - np.pi / 2.0


class PlugInEnv(ContactRichEnv):
    """Insert a grasped plug's rectangular pin into a socket on the table (shared scene of both plug-in tasks).

    Task: the episode starts with the plug already grasped (held by friction between the finger
    pads, its weight declared to the F/T sensor as payload) a few centimetres above the socket. The
    pin must be aligned with the hole in x, y and yaw, guided past the 1 mm entrance chamfer and
    pushed down until the plug's shoulder seats on the socket top. A rectangular pin makes yaw
    misalignment block insertion; the grasp can slip under large rim forces.

    Randomisation: socket x, y uniform within +-4 cm of a nominal point and yaw within +-15 deg;
    TCP start 3-4.5 cm above the entrance, within +-1 cm in x, y and +-5 deg in yaw; in-hand
    offset of the plug up to 1 mm (TCP x, z) and 1 deg (yaw, and tilt about the grip axis). The
    state observation gives the socket entrance position and yaw (as cos, sin) with this episode's
    perception error; nothing about the hole's depth.

    Success: the pin is seated (insertion depth within 1 mm of full, i.e. the shoulder on the
    socket top) with the plug axis within 3 deg of the socket axis. Partial insertion is failure.

    Args (besides ContactRichEnv's):
        clearance: single-side gap between pin and hole wall (m); default the task's `_clearance`.
        chamfer: width of the 45-deg entrance bevel (m).
        socket_xy_range: half-width of the uniform socket x, y randomisation (m).
        socket_yaw_range: half-width of the uniform socket yaw randomisation (rad).
    """

    settle_time = 0.1  # s: the grip takes the plug's load before the F/T history starts

    # Task constants: subclasses set the pin and the fit.
    PIN_HALF_XY = (0.006, 0.003)  # pin cross-section half-size in TCP x, y
    PIN_LENGTH = 0.016
    _clearance = 5e-4  # single side
    PLUG_RGBA = (0.92, 0.92, 0.9, 1.0)
    PIN_RGBA = (0.8, 0.65, 0.3, 1.0)
    SOCKET_RGBA = (0.18, 0.2, 0.25, 1.0)
    name_prefix = "plug_in"

    def __init__(self, clearance=None, chamfer=CHAMFER, socket_xy_range=SOCKET_XY_RANGE,
                 socket_yaw_range=SOCKET_YAW_RANGE, horizon=HORIZON, **kwargs):
        clearance = self._clearance if clearance is None else clearance
        self.clearance = _checked("clearance", clearance, 5e-5, 3e-3, "a single-side gap in metres")
        self.chamfer = _checked("chamfer", chamfer, 0.0, 3e-3, "a bevel width in metres")
        self.socket_xy_range = _checked("socket_xy_range", socket_xy_range, 0.0, 0.08, "a half-width in metres")
        self.socket_yaw_range = _checked("socket_yaw_range", socket_yaw_range, 0.0, np.pi / 2,
                                         "a half-width in radians")
        self.pin_length = self.PIN_LENGTH
        self.pin_half_xy = tuple(self.PIN_HALF_XY)
        self.hole_half_xy = tuple(h + self.clearance for h in self.PIN_HALF_XY)
        self.hole_depth = self.PIN_LENGTH + HOLE_EXTRA_DEPTH
        # Nominal pin tip in the TCP frame: what the tool's drawing says (experts may use it).
        self.pin_tip_tcp_nominal = np.array((0.0, 0.0, PLUG_BODY_BOTTOM_Z + self.PIN_LENGTH))
        super().__init__(horizon=horizon, **kwargs)

    # ------------------------------------------------------------------ model
    def _task_objects(self):
        self.plug = self._build_plug()
        self.socket = self._build_socket()
        return [self.plug, self.socket]

    def _build_plug(self):
        bx, by, bz = PLUG_BODY_HALF
        px, py = self.PIN_HALF_XY
        half_len = self.PIN_LENGTH / 2.0
        plug = CompositeObject(
            name=f"{self.name_prefix}_plug",
            total_size=(bx, by, bz + half_len),
            geom_types=["box", "box"],
            geom_sizes=[(bx, by, bz), (px, py, half_len)],
            geom_locations=[(0.0, 0.0, PLUG_BODY_CENTER_Z), (0.0, 0.0, PLUG_BODY_BOTTOM_Z + half_len)],
            geom_names=["body", "pin"],
            geom_rgbas=[self.PLUG_RGBA, self.PIN_RGBA],
            geom_frictions=[PLUG_BODY_FRICTION, PIN_FRICTION],
            geom_condims=[4, 3],
            density=[PLUG_BODY_DENSITY, PIN_DENSITY],
            solref=CONTACT_SOLREF,
            solimp=CONTACT_SOLIMP,
            locations_relative_to_center=True,
            joints="default",
        )
        return plug

    def _build_socket(self):
        """Box geoms around a rectangular hole, a floor, and a 45-deg chamfer at the entrance."""
        hx, hy = self.hole_half_xy
        ox, oy = SOCKET_HALF
        top, ch, t = SOCKET_HEIGHT, self.chamfer, CHAMFER_THICKNESS
        floor_top = top - self.hole_depth
        lower_top = top - ch  # the straight walls end where the bevel starts
        boxes = []  # (name, centre, half-size, quat wxyz or None)
        boxes.append(("floor", (0.0, 0.0, floor_top / 2.0), (hx, hy, floor_top / 2.0), None))
        # Straight walls: x walls span the full y; y walls fit between them.
        for s in (1, -1):
            boxes.append((f"wall_x{'p' if s > 0 else 'n'}", (s * (hx + ox) / 2.0, 0.0, lower_top / 2.0),
                          ((ox - hx) / 2.0, oy, lower_top / 2.0), None))
            boxes.append((f"wall_y{'p' if s > 0 else 'n'}", (0.0, s * (hy + oy) / 2.0, lower_top / 2.0),
                          (hx, (oy - hy) / 2.0, lower_top / 2.0), None))
        if ch > 0.0:
            # The top ring, set back by the chamfer width so the bevel can join it.
            ztop = top - ch / 2.0
            for s in (1, -1):
                boxes.append((f"ring_x{'p' if s > 0 else 'n'}", (s * (hx + ch + ox) / 2.0, 0.0, ztop),
                              ((ox - hx - ch) / 2.0, oy, ch / 2.0), None))
                boxes.append((f"ring_y{'p' if s > 0 else 'n'}", (0.0, s * (hy + ch + oy) / 2.0, ztop),
                              (hx + ch, (oy - hy - ch) / 2.0, ch / 2.0), None))
            # Bevels: a thin box whose inner face runs from (edge, top - ch) to (edge + ch, top).
            a = ch / np.sqrt(2.0)  # half the bevel's slant length
            for name, yaw, edge, half_len in (("xp", 0.0, hx, hy + ch), ("xn", np.pi, hx, hy + ch),
                                               ("yp", np.pi / 2, hy, hx + ch), ("yn", -np.pi / 2, hy, hx + ch)):
                # In the side's own frame (outward = +x): tilt -45 deg about y, push back by t/2 along -normal.
                back = t / (2.0 * np.sqrt(2.0))
                local = np.array((edge + ch / 2.0 + back, 0.0, top - ch / 2.0 - back))
                rz = quat_to_mat(yaw_quat(yaw))
                q = quat_multiply(yaw_quat(yaw), axis_angle_to_quat(np.array((0.0, -np.pi / 4.0, 0.0))))
                boxes.append((f"chamfer_{name}", tuple(rz @ local), (a, half_len, t / 2.0), tuple(_quat_wxyz(q))))
        names, centres, sizes, quats = zip(*boxes)
        socket = CompositeObject(
            name=f"{self.name_prefix}_socket",
            total_size=(ox, oy, top / 2.0),
            geom_types=["box"] * len(boxes),
            geom_sizes=[tuple(s) for s in sizes],
            geom_locations=[tuple(c) for c in centres],
            geom_quats=list(quats),
            geom_names=list(names),
            geom_rgbas=[self.SOCKET_RGBA] * len(boxes),
            geom_frictions=[SOCKET_FRICTION] * len(boxes),
            geom_condims=[3] * len(boxes),
            density=1000.0,
            solref=CONTACT_SOLREF,
            solimp=CONTACT_SOLIMP,
            locations_relative_to_center=True,
            joints=None,  # fixed to the world; its pose is set per episode in the model
        )
        return socket

    def _load_model(self):
        super()._load_model()
        root = self.socket.get_obj()
        root.set("pos", f"{SOCKET_NOMINAL_XY[0]} {SOCKET_NOMINAL_XY[1]} {self.table_offset[2]}")
        self.model.root.find("option").set("noslip_iterations", str(NOSLIP_ITERATIONS))

    # ------------------------------------------------------------- references
    def _setup_references(self):
        super()._setup_references()
        model = self.sim.model
        self.plug_body_id = model.body_name2id(self.plug.root_body)
        self.socket_body_id = model.body_name2id(self.socket.root_body)
        self.plug_qpos_adr = self.sim.model.get_joint_qpos_addr(self.plug.joints[0])[0]
        self.plug_qvel_adr = self.sim.model.get_joint_qvel_addr(self.plug.joints[0])[0]
        self.pin_geom_id = model.geom_name2id(f"{self.plug.naming_prefix}pin")
        self.plug_body_geom_id = model.geom_name2id(f"{self.plug.naming_prefix}body")
        self.socket_geom_ids = frozenset(model.geom_name2id(g) for g in self.socket.contact_geoms)
        self.plug_mass = float(model.body_subtreemass[self.plug_body_id])
        self.plug_com_local = model.body_ipos[self.plug_body_id].copy()

    # ----------------------------------------------------------------- reset
    def _reset_task(self):
        rng = self.rng
        m, d = self.sim.model._model, self.sim.data._data
        # Socket pose (a fixed body: its pose lives in the model).
        xy = np.asarray(SOCKET_NOMINAL_XY) + rng.uniform(-self.socket_xy_range, self.socket_xy_range, 2)
        self.socket_yaw = float(rng.uniform(-self.socket_yaw_range, self.socket_yaw_range))
        m.body_pos[self.socket_body_id] = (xy[0], xy[1], self.table_offset[2])
        m.body_quat[self.socket_body_id] = _quat_wxyz(yaw_quat(self.socket_yaw))
        self.socket_entrance = np.array((xy[0], xy[1], self.table_offset[2] + SOCKET_HEIGHT))
        # Arm a few cm above the socket, slightly off in x, y and yaw.
        start = self.socket_entrance + np.array((*rng.uniform(-START_XY_RANGE, START_XY_RANGE, 2), 0.0))
        start[2] += rng.uniform(*START_TIP_HEIGHT) + self.pin_tip_tcp_nominal[2]
        self.set_arm_to_tcp_pose(start, tcp_quat_for_yaw(rng.uniform(-START_YAW_RANGE, START_YAW_RANGE)))
        # The plug in the grip, with a small in-hand offset (x, z; yaw and tilt about the grip axis).
        off_pos = np.array((rng.uniform(-1, 1), 0.0, rng.uniform(-1, 1))) * IN_HAND_POS_RANGE
        off_rot = np.array((0.0, rng.uniform(-1, 1), rng.uniform(-1, 1))) * IN_HAND_ANGLE_RANGE
        self.in_hand_pos, self.in_hand_quat = off_pos, axis_angle_to_quat(off_rot)
        tcp_pos, tcp_quat = self.tcp_pose()
        plug_pos = tcp_pos + quat_to_mat(tcp_quat) @ off_pos
        plug_quat = quat_multiply(tcp_quat, self.in_hand_quat)
        d.qpos[self.plug_qpos_adr:self.plug_qpos_adr + 7] = np.concatenate((plug_pos, _quat_wxyz(plug_quat)))
        d.qvel[self.plug_qvel_adr:self.plug_qvel_adr + 6] = 0.0
        d.qpos[self.finger_qpos_idx] = PLUG_BODY_HALF[1]  # pads on the plug's faces
        d.ctrl[self.gripper_actuator_id] = GRIP_COMMAND_WIDTH / 2.0
        com_tcp = off_pos + quat_to_mat(self.in_hand_quat) @ self.plug_com_local
        self.wrench_sensor.set_payload(self.plug_mass, com_tcp)
        # This episode's pose-estimation error of the socket (drawn once).
        self._perception_pos_err, yaw_err = self.perception_error(3, 1)
        self._perception_yaw_err = float(yaw_err[0])

    # ------------------------------------------------------------ task hooks
    def _perceived_object_state(self):
        yaw = self.socket_yaw + self._perception_yaw_err
        return OrderedDict(
            socket_pos=self.socket_entrance + self._perception_pos_err,  # entrance centre (3,)
            socket_yaw=np.array((np.cos(yaw), np.sin(yaw))),  # (2,), hole long side
        )

    def task_geometry(self):
        geometry = super().task_geometry()
        tip_plug = np.array((0.0, 0.0, PLUG_BODY_BOTTOM_Z + self.pin_length))
        tip = self.in_hand_pos + quat_to_mat(self.in_hand_quat) @ tip_plug
        geometry.update(
            socket_entrance=[float(v) for v in self.socket_entrance],
            socket_yaw=float(self.socket_yaw),
            full_depth=float(self.pin_length),
            hole_depth=float(self.hole_depth),
            hole_half_xy=[float(v) for v in self.hole_half_xy],
            pin_half_xy=[float(v) for v in self.pin_half_xy],
            clearance=float(self.clearance),
            chamfer=float(self.chamfer),
            pin_tip_tcp=[float(v) for v in tip],  # true pin tip in the TCP frame (with the in-hand offset)
            in_hand_offset=[float(v) for v in self.in_hand_pos],
        )
        return geometry

    # ------------------------------------------------------ success, evaluate
    def plug_pose(self):
        """Plug body (position (3,), rotation matrix (3, 3)) in the world frame."""
        d = self.sim.data
        return d.body_xpos[self.plug_body_id].copy(), d.body_xmat[self.plug_body_id].reshape(3, 3).copy()

    def _insertion_quantities(self):
        pos, rot = self.plug_pose()
        s_rot = quat_to_mat(yaw_quat(self.socket_yaw))
        tip = pos + rot @ np.array((0.0, 0.0, PLUG_BODY_BOTTOM_Z + self.pin_length))
        local_tip = s_rot.T @ (tip - self.socket_entrance)  # socket frame, z up
        axis = s_rot.T @ rot[:, 2]  # plug axis (pointing down along the pin) in the socket frame
        axis_err = np.degrees(np.arccos(np.clip(-axis[2], -1.0, 1.0)))
        plug_x = s_rot.T @ rot[:, 0]
        yaw_err = np.degrees(wrap_half_turn(np.arctan2(plug_x[1], plug_x[0])))
        depth = -local_tip[2]
        # Below the bevel the socket is solid outside the hole: a tip centre off the hole's clearance
        # band there (by more than any contact penetration) has gone into a wall.
        off_band = np.max(np.abs(local_tip[:2]) - self.clearance) > WALL_TOLERANCE
        return OrderedDict(
            insertion_depth=float(depth),  # pin tip below the entrance plane (m)
            full_depth=float(self.pin_length),
            depth_error=float(self.pin_length - depth),  # > 0: not fully seated
            axis_angle_error=float(axis_err),  # deg
            lateral_error=float(np.hypot(local_tip[0], local_tip[1])),  # pin tip vs hole axis (m)
            yaw_error=float(yaw_err),  # deg, in [-90, 90)
            pin_in_wall=bool(depth > self.chamfer + WALL_TOLERANCE and off_band),
        )

    def pin_penetration(self):
        """Deepest penetration (m) of the plug into the socket this step (0 if not touching)."""
        d = self.sim.data
        deepest = 0.0
        plug_geoms = (self.pin_geom_id, self.plug_body_geom_id)
        for i in range(d.ncon):
            c = d.contact[i]
            pair = (c.geom1, c.geom2)
            if (pair[0] in plug_geoms and pair[1] in self.socket_geom_ids) or \
               (pair[1] in plug_geoms and pair[0] in self.socket_geom_ids):
                deepest = max(deepest, -c.dist)
        return deepest

    def reward(self, action=None):
        return float(self._check_success())

    def _check_success(self):
        q = self._insertion_quantities()
        return q["depth_error"] <= SUCCESS_DEPTH_TOL and q["axis_angle_error"] <= SUCCESS_AXIS_TOL_DEG

    def evaluate(self):
        out = super().evaluate()
        out.update(self._insertion_quantities())
        out["penetration"] = self.pin_penetration()
        return out


class ChargerPlugIn(PlugInEnv):
    """Charger plug-in: a 12 x 6 mm pin, 16 mm long, in a hole with 0.5 mm clearance per side.

    Task, randomisation and success as in `PlugInEnv`: the plug starts grasped above the socket;
    the socket's pose (x, y +-4 cm, yaw +-15 deg) and the in-hand offset are random; success is
    the shoulder seated (depth within 1 mm of 16 mm) with the pin axis within 3 deg.
    """

    PIN_HALF_XY = (0.006, 0.003)
    PIN_LENGTH = 0.016
    _clearance = 5e-4
    PLUG_RGBA = (0.93, 0.93, 0.9, 1.0)  # white charger body
    PIN_RGBA = (0.8, 0.65, 0.3, 1.0)  # brass
    SOCKET_RGBA = (0.16, 0.18, 0.24, 1.0)  # dark grey socket on the white table
    name_prefix = "charger"


class USBPlugIn(PlugInEnv):
    """USB plug-in: a 12 x 4.5 mm pin, 12 mm long, in a hole with 0.25 mm clearance per side.

    Task, randomisation and success as in `PlugInEnv`; the thinner pin and the tighter fit make
    insertion sensitive to small planar and yaw misalignment (stick-slip, edge contact).
    """

    PIN_HALF_XY = (0.006, 0.00225)
    PIN_LENGTH = 0.012
    _clearance = 2.5e-4
    PLUG_RGBA = (0.75, 0.16, 0.12, 1.0)  # red USB body: stands out from the black fingers
    PIN_RGBA = (0.78, 0.8, 0.83, 1.0)  # steel shell
    SOCKET_RGBA = (0.12, 0.3, 0.7, 1.0)  # blue port block
    name_prefix = "usb"


# ------------------------------------------------------------------ labeller
CONTACT_ON_N = 2.0  # |F| above this starts a contact (free-space readings stay below ~0.3 N) ...
CONTACT_OFF_N = 1.0  # ... and below this ends it (hysteresis against noise at the threshold)
LIFT_OFF_HEIGHT = 0.0003  # out of contact with the pin tip this far above the entrance = retreating
PULL_OUT_RISE = 0.001  # m over two steps: in the hole and rising this fast = pulling out (recovery)


def contact_labels(wrench, on=CONTACT_ON_N, off=CONTACT_OFF_N):
    """Contact (T,) int from the force magnitude with hysteresis."""
    force = np.linalg.norm(np.asarray(wrench, dtype=np.float64)[:, :3], axis=1)
    contact = np.zeros(len(force), dtype=np.int64)
    state = False
    for t, f in enumerate(force):
        state = f > off if state else f > on
        contact[t] = state
    return contact


def pin_depth(tcp_pose, geometry):
    """Pin tip depth below the socket entrance (T,), from the TCP pose and the true tool/socket geometry."""
    tcp_pose = np.asarray(tcp_pose, dtype=np.float64)
    rot = quat_to_mat(tcp_pose[:, 3:7])  # (T, 3, 3)
    tip = tcp_pose[:, :3] + rot @ np.asarray(geometry["pin_tip_tcp"])
    return geometry["socket_entrance"][2] - tip[:, 2]  # the socket stands level on the table


def label_plug_in(signals, geometry):
    """(contact (T,), phase (T,)) of a plug-in episode, from wrench and TCP pose only.

    approach until the first contact; then search while the pin tip is at or above the entrance
    (touching, or briefly lifting off in the chamfer); recovery when it is off the socket above the
    entrance after a contact (retreat, re-centre, descend again) or pulling out of the hole; insert
    once it is more than ENTRY_DEPTH below the entrance; done from the step it is within
    SUCCESS_DEPTH_TOL of full depth on. Contact: |F| with hysteresis (the payload is compensated).
    """
    contact = contact_labels(signals["wrench"])
    depth = pin_depth(signals["tcp_pose"], geometry)
    z = np.asarray(signals["tcp_pose"], dtype=np.float64)[:, 2]
    rising = np.zeros(len(z), dtype=bool)
    rising[2:] = z[2:] - z[:-2] > PULL_OUT_RISE
    full = geometry["full_depth"]
    idx = {name: k for k, name in enumerate(PHASE_NAMES)}
    phase = np.empty(len(contact), dtype=np.int64)
    current = idx["approach"]
    for t in range(len(contact)):
        if current == idx["done"] or depth[t] >= full - SUCCESS_DEPTH_TOL:
            current = idx["done"]
        elif depth[t] > ENTRY_DEPTH:
            current = idx["recovery"] if rising[t] else idx["insert"]
        elif contact[t]:
            current = idx["search"]
        elif current != idx["approach"] and depth[t] < -LIFT_OFF_HEIGHT:
            current = idx["recovery"]
        phase[t] = current
    return contact, phase


# --------------------------------------------------------------- task specs
def plug_in_metrics(evaluations, phases):
    """Per-episode figures: success (seated and aligned), final depth and axis errors, recoveries."""
    last = evaluations[-1]
    phases = np.asarray(phases)
    recovery = PHASE_NAMES.index("recovery")
    starts = np.flatnonzero((phases[1:] == recovery) & (phases[:-1] != recovery)) if len(phases) > 1 else []
    return {
        "success": float(last["success"]),
        "depth_error_mm": 1000.0 * last["depth_error"],
        "axis_angle_error_deg": last["axis_angle_error"],
        "recoveries": float(len(starts)),
        "max_penetration_mm": 1000.0 * max(e["penetration"] for e in evaluations),
    }


def _plug_in_expert(env, rng):
    # Imported here: the expert module reads this module's geometry helpers.
    from robosuite_tasks.experts.plug_in_expert import PlugInExpert

    return PlugInExpert(env, rng)


PLUG_IN_METRICS = ("success", "depth_error_mm", "axis_angle_error_deg", "recoveries", "max_penetration_mm")
# Paper Table I. Teachers in the spec's sign convention (compliance along the measured external
# wrench): search yields to tangential friction and the jamming torque (x, y, yaw); insert tracks
# F_z* (pushes on while F_z > F_z*) and relieves the torque about the axis.
PLUG_IN_PHASES = (
    Phase("approach"),
    Phase("search", ("x", "y", "yaw"), comply_teacher(("x", "y", "yaw"))),
    Phase("recovery"),
    Phase("insert", ("z", "yaw"), force_tracking_teacher(fz_target=INSERT_FZ_TARGET, comply_channels=("yaw",))),
    Phase("done"),
)


CHARGER_SPEC = register_task(TaskSpec(
    name="charger",
    env="ChargerPlugIn",
    phases=PLUG_IN_PHASES,
    labeller=label_plug_in,
    expert=_plug_in_expert,
    horizon=HORIZON,
    metrics=PLUG_IN_METRICS,
    episode_metrics=plug_in_metrics,
    gym_id="ChargerPlugIn-v0",
    description="Charger plug-in: 12 x 6 mm pin, 0.5 mm clearance, socket pose randomised; seated and within 3 deg",
))
USB_SPEC = register_task(replace(
    CHARGER_SPEC,
    name="usb",
    env="USBPlugIn",
    gym_id="USBPlugIn-v0",
    description="USB plug-in: 12 x 4.5 mm pin, 0.25 mm clearance, socket pose randomised; seated and within 3 deg",
))
