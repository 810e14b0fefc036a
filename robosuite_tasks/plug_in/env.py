"""Plug-in tasks: ChargerPlugIn and USBPlugIn (paper Sec. IV-B, tasks (i) and (ii)).

A grasped plug with a rectangular pin is inserted into a socket fixed on the table. Both tasks share
one scene (`PlugInEnv`) and differ in the pin's cross-section, its length and the clearance: the
USB pin is thinner and fits tighter, so small planar or yaw misalignments block it.
"""

import math
from collections import OrderedDict

import numpy as np

from phaforce_bench.lib.spec import EnvParameter
from phaforce_bench.lib.geometry import (
    axis_angle_to_quat,
    quat_multiply,
    quat_to_mat,
    quat_xyzw_to_wxyz,
    tcp_down_quat,
    wrap_half_turn,
    yaw_to_quat,
)
from robosuite_tasks.contact_env import ContactRichEnv
from robosuite_tasks.plug_in.constants import (
    CHAMFER,
    GRIP_COMMAND_WIDTH,
    HOLE_EXTRA_DEPTH,
    HORIZON,
    IN_HAND_ANGLE_RANGE,
    IN_HAND_POS_RANGE,
    NOSLIP_ITERATIONS,
    PLUG_BODY_BOTTOM_Z,
    PLUG_BODY_HALF,
    SOCKET_HEIGHT,
    SOCKET_NOMINAL_XY,
    SOCKET_XY_RANGE,
    SOCKET_YAW_RANGE,
    START_TIP_HEIGHT,
    START_XY_RANGE,
    START_YAW_RANGE,
    SUCCESS_AXIS_TOL_DEG,
    SUCCESS_DEPTH_TOL,
    USB_HORIZON,
    WALL_TOLERANCE,
)
from robosuite_tasks.plug_in.objects import plug_object, socket_object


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

    PARAMETERS = (
        EnvParameter("socket_offset", float, -0.02, 0.02, "m",
                     "calibration bias of the perceived socket position along world x"),
        EnvParameter("clearance", float, 5e-5, 3e-3, "m", "single-side gap between pin and hole wall"),
        EnvParameter("chamfer", float, 0.0, 3e-3, "m", "width of the 45-deg entrance bevel"),
        EnvParameter("socket_xy_range", float, 0.0, 0.08, "m", "half-width of the socket x, y randomisation"),
        EnvParameter("socket_yaw_range", float, 0.0, np.pi / 2, "rad", "half-width of the socket yaw randomisation"),
    )

    def __init__(self, clearance=None, chamfer=CHAMFER, socket_xy_range=SOCKET_XY_RANGE,
                 socket_yaw_range=SOCKET_YAW_RANGE, socket_offset=0.0, horizon=HORIZON, **kwargs):
        """socket_offset: a calibration bias (m) of the perceived socket position along world x, added to each
        episode's perception error (0 in the tasks; `phaforce-bench run --sweep socket_offset=...` varies it)."""
        clearance = self._clearance if clearance is None else clearance
        self.socket_offset = self.check_parameter("socket_offset", socket_offset)
        self.clearance = self.check_parameter("clearance", clearance)
        self.chamfer = self.check_parameter("chamfer", chamfer)
        self.socket_xy_range = self.check_parameter("socket_xy_range", socket_xy_range)
        self.socket_yaw_range = self.check_parameter("socket_yaw_range", socket_yaw_range)
        self.pin_length = self.PIN_LENGTH
        self.pin_half_xy = tuple(self.PIN_HALF_XY)
        self.hole_half_xy = tuple(h + self.clearance for h in self.PIN_HALF_XY)
        self.hole_depth = self.PIN_LENGTH + HOLE_EXTRA_DEPTH
        # Nominal pin tip in the TCP frame: what the tool's drawing says (experts may use it).
        self.pin_tip_tcp_nominal = np.array((0.0, 0.0, PLUG_BODY_BOTTOM_Z + self.PIN_LENGTH))
        super().__init__(horizon=horizon, **kwargs)

    # ------------------------------------------------------------------ model
    def _load_model(self):
        super()._load_model()  # adds _task_objects()
        root = self.socket.get_obj()
        root.set("pos", f"{SOCKET_NOMINAL_XY[0]} {SOCKET_NOMINAL_XY[1]} {self.table_offset[2]}")
        self.model.root.find("option").set("noslip_iterations", str(NOSLIP_ITERATIONS))

    def _task_objects(self):
        self.plug = plug_object(f"{self.name_prefix}_plug", self.PIN_HALF_XY, self.PIN_LENGTH, self.PLUG_RGBA,
                                self.PIN_RGBA)
        self.socket = socket_object(f"{self.name_prefix}_socket", self.hole_half_xy, self.hole_depth, self.chamfer,
                                    self.SOCKET_RGBA)
        return [self.plug, self.socket]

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
        # Geom-id lookup tables for the contact scan of pin_penetration.
        self._is_plug_geom = np.zeros(model.ngeom, dtype=bool)
        self._is_plug_geom[[self.pin_geom_id, self.plug_body_geom_id]] = True
        self._is_socket_geom = np.zeros(model.ngeom, dtype=bool)
        self._is_socket_geom[list(self.socket_geom_ids)] = True
        self._rotations_of = None  # (socket_yaw, in-hand quaternion) of the cached _episode_rotations

    # ----------------------------------------------------------------- reset
    def _reset_task(self):
        rng = self.rng
        m, d = self.sim.model._model, self.sim.data._data
        # Socket pose (a fixed body: its pose lives in the model).
        xy = np.asarray(SOCKET_NOMINAL_XY) + rng.uniform(-self.socket_xy_range, self.socket_xy_range, 2)
        self.socket_yaw = float(rng.uniform(-self.socket_yaw_range, self.socket_yaw_range))
        m.body_pos[self.socket_body_id] = (xy[0], xy[1], self.table_offset[2])
        m.body_quat[self.socket_body_id] = quat_xyzw_to_wxyz(yaw_to_quat(self.socket_yaw))
        self.socket_entrance = np.array((xy[0], xy[1], self.table_offset[2] + SOCKET_HEIGHT))
        # Arm a few cm above the socket, slightly off in x, y and yaw.
        start = self.socket_entrance + np.array((*rng.uniform(-START_XY_RANGE, START_XY_RANGE, 2), 0.0))
        start[2] += rng.uniform(*START_TIP_HEIGHT) + self.pin_tip_tcp_nominal[2]
        self.set_arm_to_tcp_pose(start, tcp_down_quat(rng.uniform(-START_YAW_RANGE, START_YAW_RANGE)))
        # The plug in the grip, with a small in-hand offset (x, z; yaw and tilt about the grip axis).
        off_pos = np.array((rng.uniform(-1, 1), 0.0, rng.uniform(-1, 1))) * IN_HAND_POS_RANGE
        off_rot = np.array((0.0, rng.uniform(-1, 1), rng.uniform(-1, 1))) * IN_HAND_ANGLE_RANGE
        self.in_hand_pos, self.in_hand_quat = off_pos, axis_angle_to_quat(off_rot)
        tcp_pos, tcp_quat = self.tcp_pose()
        plug_pos = tcp_pos + quat_to_mat(tcp_quat) @ off_pos
        plug_quat = quat_multiply(tcp_quat, self.in_hand_quat)
        d.qpos[self.plug_qpos_adr:self.plug_qpos_adr + 7] = np.concatenate((plug_pos, quat_xyzw_to_wxyz(plug_quat)))
        d.qvel[self.plug_qvel_adr:self.plug_qvel_adr + 6] = 0.0
        d.qpos[self.finger_qpos_idx] = PLUG_BODY_HALF[1]  # pads on the plug's faces
        d.ctrl[self.gripper_actuator_id] = GRIP_COMMAND_WIDTH / 2.0
        com_tcp = off_pos + quat_to_mat(self.in_hand_quat) @ self.plug_com_local
        self.wrench_sensor.set_payload(self.plug_mass, com_tcp)
        # This episode's pose-estimation error of the socket (drawn once).
        self._perception_pos_err, yaw_err = self.perception_error(3, 1)
        self._perception_yaw_err = float(yaw_err[0])

    # ------------------------------------------------------- perception, geometry
    def _perceived_object_state(self):
        yaw = self.socket_yaw + self._perception_yaw_err
        return OrderedDict(
            socket_pos=self.socket_entrance + self._perception_pos_err + (self.socket_offset, 0.0, 0.0),  # entrance (3,)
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

    # ------------------------------------------------------------ quantities
    def plug_pose(self):
        """Plug body (position (3,), rotation matrix (3, 3)) in the world frame."""
        d = self.sim.data
        return d.body_xpos[self.plug_body_id].copy(), d.body_xmat[self.plug_body_id].reshape(3, 3).copy()

    def _episode_rotations(self):
        """The socket's rotation and the plug's in-hand rotation: fixed over an episode, so computed once
        (again whenever the socket yaw or the in-hand offset changed: a reset)."""
        key = (self.socket_yaw, tuple(self.in_hand_quat))
        if key != self._rotations_of:
            self._rotations = (quat_to_mat(yaw_to_quat(self.socket_yaw)), quat_to_mat(self.in_hand_quat))
            self._rotations_of = key
        return self._rotations

    def _insertion_quantities(self):
        d = self.sim.data._data
        pos, rot = d.xpos[self.plug_body_id], d.xmat[self.plug_body_id].reshape(3, 3)
        s_rot = self._episode_rotations()[0]
        tip = pos + rot[:, 2] * (PLUG_BODY_BOTTOM_Z + self.pin_length)  # the pin tip: along the plug's z axis
        # Socket frame (z up), each vector as s_rot^T v: the scalars below are plain floats (math, not numpy).
        x, y, z = ((tip - self.socket_entrance) @ s_rot).tolist()
        axis_z = float(rot[:, 2] @ s_rot[:, 2])  # plug axis (pointing down along the pin), its socket-frame z
        plug_x = rot[:, 0] @ s_rot
        axis_err = math.degrees(math.acos(min(max(-axis_z, -1.0), 1.0)))
        yaw_err = math.degrees(float(wrap_half_turn(math.atan2(plug_x[1], plug_x[0]))))
        depth = -z
        # Below the bevel the socket is solid outside the hole: a tip centre off the hole's clearance
        # band there (by more than any contact penetration) has gone into a wall.
        off_band = max(abs(x), abs(y)) - self.clearance > WALL_TOLERANCE
        local_tip = (x, y)
        return OrderedDict(
            insertion_depth=float(depth),  # pin tip below the entrance plane (m)
            full_depth=float(self.pin_length),
            depth_error=float(self.pin_length - depth),  # > 0: not fully seated
            axis_angle_error=float(axis_err),  # deg
            lateral_error=math.hypot(*local_tip),  # pin tip vs hole axis (m)
            yaw_error=float(yaw_err),  # deg, in [-90, 90)
            pin_in_wall=bool(depth > self.chamfer + WALL_TOLERANCE and off_band),
        )

    def pin_penetration(self):
        """Deepest penetration (m) of the plug into the socket this step (0 if not touching)."""
        d = self.sim.data._data
        n = d.ncon
        if n == 0:
            return 0.0
        con = d.contact
        g1, g2 = con.geom1[:n], con.geom2[:n]
        pair = (self._is_plug_geom[g1] & self._is_socket_geom[g2]) | (self._is_plug_geom[g2] & self._is_socket_geom[g1])
        return float(max(0.0, -con.dist[:n][pair].min())) if pair.any() else 0.0

    # --------------------------------------------------------------- success
    def _check_success(self):
        return self._seated(self._insertion_quantities())

    @staticmethod
    def _seated(q):
        """Success from the insertion quantities: the shoulder seated with the pin axis aligned."""
        return q["depth_error"] <= SUCCESS_DEPTH_TOL and q["axis_angle_error"] <= SUCCESS_AXIS_TOL_DEG

    def in_hand_slip(self):
        """How far the plug has moved in the grip since the reset: (shift (m), rotation (deg)) of its pose in the
        TCP frame against the reset's in-hand offset."""
        pos, rot = self.plug_pose()
        d = self.sim.data._data
        r_tcp = d.site_xmat[self.tcp_site_id].reshape(3, 3)
        shift = np.linalg.norm(r_tcp.T @ (pos - d.site_xpos[self.tcp_site_id]) - self.in_hand_pos)
        turned = self._episode_rotations()[1].T @ r_tcp.T @ rot
        angle = np.degrees(np.arccos(np.clip((np.trace(turned) - 1.0) / 2.0, -1.0, 1.0)))
        return float(shift), float(angle)

    def evaluate(self):
        """Base dict (success, unstable) + insertion_depth, full_depth, depth_error (m), axis_angle_error (deg),
        lateral_error (m), yaw_error (deg), pin_in_wall, penetration (m), in_hand_shift (m), in_hand_rotation (deg)."""
        q = self._insertion_quantities()
        out = self._evaluation(self._seated(q), q)
        out["penetration"] = self.pin_penetration()
        out["in_hand_shift"], out["in_hand_rotation"] = self.in_hand_slip()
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

    def __init__(self, horizon=USB_HORIZON, **kwargs):  # the slower search of the tighter fit: 37 s (constants.py)
        super().__init__(horizon=horizon, **kwargs)
    PLUG_RGBA = (0.75, 0.16, 0.12, 1.0)  # red USB body: stands out from the black fingers
    PIN_RGBA = (0.78, 0.8, 0.83, 1.0)  # steel shell
    SOCKET_RGBA = (0.12, 0.3, 0.7, 1.0)  # blue port block
    name_prefix = "usb"
