"""DrawerOpening: grasp a drawer's handle, break its detent, pull it open without binding.

Phases (paper Sec. IV-B, Table "Corrective subspaces"): pick, unlock, pull, done. The gripper
grasps the handle horizontally with its TCP z axis pointing into the drawer front along the
drawer's axis, so pulling is a motion along -z_TCP and the TCP-frame channels x, y, roll and pitch
are exactly the directions orthogonal to the pull: the ones where compliance relieves binding.
That is what makes the paper's table consistent: unlock activates (x, y), pull activates
(x, y, roll, pitch), and z (the pull itself) and yaw (a twist about the pull axis) stay forbidden.

Drawer physics, evaluated at every physics substep (`_physics_substep`) by setting the Coulomb
friction (`dof_frictionloss`, which MuJoCo solves with stiction) of the drawer's slide joint:

    friction = F_break + mu_bind |F_lat|   while the opening is below DETENT_TRAVEL (the detent),
             = F_kin   + mu_bind |F_lat|   beyond it,
             = JAM_FRICTION                while jammed,

with F_lat the contact force the gripper exerts on the drawer orthogonal to the drawer's axis,
low-passed over LATERAL_FILTER_TAU. The drawer jams when |F_lat| exceeds `jam_force` and frees
again once |F_lat| falls below JAM_RELEASE_RATIO * jam_force: pulling off-axis binds it.
"""

import xml.etree.ElementTree as ET
from collections import OrderedDict

import mujoco
import numpy as np
from robosuite.models.objects import MujocoGeneratedObject

from phaforce_bench.geometry import mat_to_quat
from phaforce_bench.registry import register_task
from phaforce_bench.spec import Phase, TaskSpec, comply_teacher
from robosuite_tasks.contact_env import TABLE_TOP_Z, ContactRichEnv

# ---------------------------------------------------------------- geometry
# Cabinet frame C: origin at the centre of the cabinet's front face on the table top, x_C into the
# cabinet (front to back), z_C up. The drawer opens along -x_C. Sizes named HALF are half-sizes (m).
CABINET_HALF_DEPTH = 0.11  # x_C
CABINET_HALF_WIDTH = 0.14  # y_C
CABINET_HEIGHT = 0.20  # z_C, from the table top
CABINET_WALL = 0.006  # half thickness of the carcass panels
DRAWER_FRONT_HALF_SIZE = (0.009, 0.135, 0.085)  # thickness, width, height of the front panel
DRAWER_BOX_HALF_DEPTH = 0.095  # the box behind the front, inside the carcass
DRAWER_BOX_HALF_WIDTH = 0.125
DRAWER_BOX_HEIGHT = 0.10
DRAWER_BOX_WALL = 0.004
DRAWER_MASS = 1.0  # kg
DRAWER_DAMPING = 5.0  # N*s/m, viscous part of the slide
DRAWER_TRAVEL = 0.19  # slide range (m): a full-extension slide, the box's back reaches the carcass front
HANDLE_HALF_SIZE = (0.009, 0.010, 0.05)  # bar: depth (x_C), width between the pads (y_C), length (z_C)
HANDLE_STANDOFF = 0.035  # bar centre in front of the drawer front panel
HANDLE_HEIGHT = 0.10  # bar centre above the table top
HANDLE_POST_HALF = 0.006  # square posts holding the bar to the front, at its ends
HANDLE_POST_Z = 0.042  # posts at +-this from the bar centre: clear of the 24 mm wide fingers
HANDLE_WIDTH = 2 * HANDLE_HALF_SIZE[1]  # what the closed gripper reads on the handle
CABINET_RGBA = (0.45, 0.30, 0.18, 1.0)  # dark wood
DRAWER_RGBA = (0.86, 0.74, 0.52, 1.0)  # light wood: the moving part reads apart from the carcass
HANDLE_RGBA = (0.15, 0.40, 0.85, 1.0)  # blue: distinct from the grey fingers and the wood

# ------------------------------------------------------------- placement
# The cabinet stands on the right of the table (seen from the robot) with its front toward +y, so the
# drawer opens across the table: pulling straight at the robot would drive the wrist, 0.38 m behind
# the TCP on the pull axis, into the robot's base, and the external cameras (front corners) would see
# only the cabinet's back. This way the left camera sees the front and the arm keeps ~0.9 rad of
# joint margin over the whole pull.
CABINET_POS = (0.0, -0.14)  # nominal front-face centre (world x, y); handle at y ~ -0.087
CABINET_YAW = -np.pi / 2  # nominal yaw of x_C: into the cabinet = world -y, opening along +y
CABINET_POS_RANGE = (0.03, 0.02)  # +- world x (across the drawer), y (along it) per episode
CABINET_YAW_RANGE = np.deg2rad(10.0)  # +- yaw per episode
START_TCP_POS = (0.0, 0.06, 0.95)  # nominal start of the TCP: in front of and above the handle
START_POS_RANGE = 0.015  # +- per axis
START_YAW_RANGE = np.deg2rad(5.0)
START_WIDTH = 0.05  # open gripper at the start
# Joint seed of the horizontal-grasp posture (IK at the nominal start pose, wrist above the TCP):
# the start-pose IK converges from here in a few iterations.
HORIZONTAL_SEED_QPOS = np.array([0.62, -1.28, -0.27, 1.79, -1.0, 0.18, -0.2])

# --------------------------------------------------------------- physics
DETENT_TRAVEL = 0.004  # m: the detent holds over the first 4 mm of travel
# N, F_break drawn per episode. The closed gripper holds ~22 N along the bar (15 N of squeeze shared by
# the two pads, friction 1.5), so the detent must break well below that.
BREAKAWAY_FORCE_RANGE = (10.0, 14.0)
KINETIC_FRICTION_RANGE = (2.0, 4.0)  # N, F_kin drawn per episode
BINDING_COEFF = 0.5  # mu_bind: N of friction per N of lateral load
JAM_FORCE = 6.0  # N of lateral load at which the drawer jams
JAM_RELEASE_RATIO = 0.5  # it frees below this fraction of JAM_FORCE (hysteresis: no chatter)
JAM_FRICTION = 150.0  # N: far more than the grasp can transmit (~22 N), so a jammed drawer stays shut
LATERAL_FILTER_TAU = 0.02  # s: contact-force chatter between pads and bar must not jam the drawer
# Stiction of the friction constraint: near-rigid, so a sub-breakaway pull does not creep.
FRICTION_SOLREF = (0.005, 1.0)
FRICTION_SOLIMP = (0.9999, 0.9999, 0.001)

# ----------------------------------------------------------------- task
SUCCESS_OPENING = 0.15  # m: the drawer counts as open from here
GRASP_CONTACT_GEOMS = ("finger_left_pad", "finger_right_pad")
DEFAULT_HORIZON = 360  # control steps: 15 s at 24 Hz; the expert needs ~8 s


def _fmt(values):
    return " ".join(f"{float(v):.6g}" for v in np.atleast_1d(values))


def _box(parent, name, pos, size, rgba, **extra):
    """A collision box and its visual twin (robosuite renders only group 1)."""
    # contype 0 / conaffinity 1: touched by the robot (contype 1), never by the cabinet or drawer
    # themselves, so the slide joint alone guides the drawer.
    common = dict(type="box", pos=_fmt(pos), size=_fmt(size))
    ET.SubElement(parent, "geom", name=name, rgba=_fmt(rgba), contype="0", conaffinity="1", group="0",
                  **common, **extra)
    ET.SubElement(parent, "geom", name=name + "_vis", rgba=_fmt(rgba), contype="0", conaffinity="0", group="1",
                  mass="0", **common)


class CabinetObject(MujocoGeneratedObject):
    """A fixed cabinet (carcass of boxes) with one drawer on a slide joint and a vertical bar handle.

    Root body frame = the cabinet frame C (see the module constants). The drawer body is a child of
    the root with a slide joint along -x_C (its qpos is the opening in metres).
    """

    def __init__(self, name="cabinet"):
        super().__init__(obj_type="all", duplicate_collision_geoms=False)
        self._name = name
        self._obj = self._get_object_subtree()
        self._get_object_properties()

    def _get_object_subtree(self):
        d, w, h, t = CABINET_HALF_DEPTH, CABINET_HALF_WIDTH, CABINET_HEIGHT, CABINET_WALL
        root = ET.Element("body", name="root")
        for name, pos, size in (
            ("bottom", (d, 0, t), (d, w, t)),
            ("top", (d, 0, h - t), (d, w, t)),
            ("left", (d, w - t, h / 2), (d, t, h / 2)),
            ("right", (d, -(w - t), h / 2), (d, t, h / 2)),
            ("back", (2 * d - t, 0, h / 2), (t, w, h / 2)),
        ):
            _box(root, f"carcass_{name}", pos, size, CABINET_RGBA)
        drawer = ET.SubElement(root, "body", name="drawer", pos="0 0 0")
        ET.SubElement(drawer, "inertial", pos=_fmt((DRAWER_BOX_HALF_DEPTH, 0, HANDLE_HEIGHT)),
                      mass=_fmt(DRAWER_MASS), diaginertia=_fmt((0.01, 0.005, 0.01)))
        ET.SubElement(drawer, "joint", name="slide", type="slide", axis="-1 0 0", limited="true",
                      range=_fmt((0.0, DRAWER_TRAVEL)), damping=_fmt(DRAWER_DAMPING), armature="0.1",
                      frictionloss=_fmt(BREAKAWAY_FORCE_RANGE[1]), solreffriction=_fmt(FRICTION_SOLREF),
                      solimpfriction=_fmt(FRICTION_SOLIMP))
        ft, fw, fh = DRAWER_FRONT_HALF_SIZE
        bd, bw, bh, bt = DRAWER_BOX_HALF_DEPTH, DRAWER_BOX_HALF_WIDTH, DRAWER_BOX_HEIGHT, DRAWER_BOX_WALL
        z0 = 2 * t + 0.003  # the box rides just above the carcass bottom
        for name, pos, size in (
            ("front", (-ft, 0, HANDLE_HEIGHT), (ft, fw, fh)),
            ("box_bottom", (bd, 0, z0 + bt), (bd, bw, bt)),
            ("box_left", (bd, bw - bt, z0 + bh / 2), (bd, bt, bh / 2)),
            ("box_right", (bd, -(bw - bt), z0 + bh / 2), (bd, bt, bh / 2)),
            ("box_back", (2 * bd - bt, 0, z0 + bh / 2), (bt, bw, bh / 2)),
        ):
            _box(drawer, f"drawer_{name}", pos, size, DRAWER_RGBA)
        bar_x = -2 * ft - HANDLE_STANDOFF
        _box(drawer, "handle", (bar_x, 0, HANDLE_HEIGHT), HANDLE_HALF_SIZE, HANDLE_RGBA, friction="1 0.005 0.0001")
        post_half_len = (HANDLE_STANDOFF - HANDLE_HALF_SIZE[0]) / 2
        for sign, name in ((1, "upper"), (-1, "lower")):
            _box(drawer, f"handle_post_{name}", (-2 * ft - post_half_len, 0, HANDLE_HEIGHT + sign * HANDLE_POST_Z),
                 (post_half_len, HANDLE_POST_HALF, HANDLE_POST_HALF), HANDLE_RGBA)
        ET.SubElement(drawer, "site", name="handle", pos=_fmt((bar_x, 0, HANDLE_HEIGHT)), size="0.004",
                      rgba="1 0 0 0", type="sphere", group="1")
        return root

    @property
    def bottom_offset(self):
        return np.zeros(3)

    @property
    def top_offset(self):
        return np.array([0.0, 0.0, CABINET_HEIGHT])

    @property
    def horizontal_radius(self):
        return float(np.hypot(2 * CABINET_HALF_DEPTH, CABINET_HALF_WIDTH))


def _check_range(name, value, lo, hi, unit):
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        v = np.full(1, np.nan)
    if v.shape != (2,) or not np.all(np.isfinite(v)) or not (lo <= v[0] <= v[1] <= hi):
        raise ValueError(f"{name}={value!r}: expected (low, high) with {lo} <= low <= high <= {hi} {unit}")
    return tuple(float(x) for x in v)


def _check_scalar(name, value, lo, hi, unit, lo_open=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r}: expected a number in {unit}") from None
    ok = np.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        raise ValueError(f"{name}={value!r}: expected a value in {'(' if lo_open else '['}{lo}, {hi}] {unit}")
    return v


class DrawerOpening(ContactRichEnv):
    """Open a drawer: grasp its bar handle, break the detent, pull it 15 cm out along its slide.

    Task: a cabinet stands on the right of the table with its front facing across it (+y); its
    single drawer carries a vertical bar handle. The robot must grasp the bar horizontally (TCP z
    into the drawer, fingers closing across the bar), overcome the detent's stiction (10-14 N over
    the first 4 mm), and pull along the drawer's axis. Lateral load on the drawer raises its
    friction, and above `jam_force` the drawer jams until the load drops: pulling along a
    misperceived axis binds it.

    Randomisation: the cabinet's position (+-3 cm across the drawer axis, +-2 cm along it) and yaw
    (+-10 deg); the detent's breakaway force (10-14 N) and the kinetic friction (2-4 N), both hidden;
    the start TCP pose (+-1.5 cm, +-5 deg yaw); the per-episode perception error of the handle
    position and the cabinet yaw (state mode).

    Success: the drawer is open by at least `success_opening` (0.15 m).

    Observations: ContactRichEnv's; in state mode `object_state` = the perceived handle position (3)
    and cabinet yaw (cos, sin), with this episode's perception error.

    Args (besides ContactRichEnv's):
        success_opening: opening (m) that counts as success, in (DETENT_TRAVEL, DRAWER_TRAVEL).
        breakaway_force_range: (low, high) N of the detent's breakaway force, in [0, 100].
        kinetic_friction_range: (low, high) N of the friction past the detent, in [0, 50].
        binding_coeff: mu_bind, N of friction per N of lateral load, in [0, 10].
        jam_force: lateral load (N) that jams the drawer, in (0, 1000].
        cabinet_yaw_range: +- yaw (rad) of the cabinet per episode, in [0, 0.35].
    """

    def __init__(
        self,
        robots="Rizon4s",
        success_opening=SUCCESS_OPENING,
        breakaway_force_range=BREAKAWAY_FORCE_RANGE,
        kinetic_friction_range=KINETIC_FRICTION_RANGE,
        binding_coeff=BINDING_COEFF,
        jam_force=JAM_FORCE,
        cabinet_yaw_range=CABINET_YAW_RANGE,
        horizon=DEFAULT_HORIZON,
        **kwargs,
    ):
        self.success_opening = _check_scalar("success_opening", success_opening, DETENT_TRAVEL, DRAWER_TRAVEL, "m",
                                             lo_open=True)
        self.breakaway_force_range = _check_range("breakaway_force_range", breakaway_force_range, 0.0, 100.0, "N")
        self.kinetic_friction_range = _check_range("kinetic_friction_range", kinetic_friction_range, 0.0, 50.0, "N")
        self.binding_coeff = _check_scalar("binding_coeff", binding_coeff, 0.0, 10.0, "N/N")
        self.jam_force = _check_scalar("jam_force", jam_force, 0.0, 1000.0, "N", lo_open=True)
        self.cabinet_yaw_range = _check_scalar("cabinet_yaw_range", cabinet_yaw_range, 0.0, 0.35, "rad")
        # Episode state, drawn in _reset_task.
        self.cabinet_pos = np.array([*CABINET_POS, TABLE_TOP_Z])
        self.cabinet_yaw = CABINET_YAW
        self.breakaway_force = self.breakaway_force_range[1]
        self.kinetic_friction = self.kinetic_friction_range[0]
        self.lateral_force = 0.0
        self.jammed = False
        self.handle_start = np.zeros(3)
        self._axis = -np.array([np.cos(CABINET_YAW), np.sin(CABINET_YAW), 0.0])
        self._pos_error, self._yaw_error = np.zeros(3), 0.0
        super().__init__(robots=robots, horizon=horizon, **kwargs)

    # ------------------------------------------------------------------ model
    def _task_objects(self):
        self.cabinet = CabinetObject("cabinet")
        return [self.cabinet]

    def _load_model(self):
        super()._load_model()
        root = self.cabinet.get_obj()
        root.set("pos", _fmt(self.cabinet_pos))
        root.set("quat", _fmt((np.cos(self.cabinet_yaw / 2), 0.0, 0.0, np.sin(self.cabinet_yaw / 2))))

    # ------------------------------------------------------------- references
    def _setup_references(self):
        super()._setup_references()
        sim = self.sim
        prefix = self.cabinet.naming_prefix
        self.cabinet_body_id = sim.model.body_name2id(self.cabinet.root_body)
        self.drawer_body_id = sim.model.body_name2id(prefix + "drawer")
        joint_id = sim.model.joint_name2id(prefix + "slide")
        self.drawer_qpos_adr = sim.model.jnt_qposadr[joint_id]
        self.drawer_dof_adr = sim.model.jnt_dofadr[joint_id]
        self.handle_site_id = sim.model.site_name2id(prefix + "handle")
        self.handle_geom_id = sim.model.geom_name2id(prefix + "handle")
        gripper = self.robots[0].gripper["right"]
        self.pad_geom_ids = np.array([sim.model.geom_name2id(gripper.naming_prefix + g)
                                      for g in GRASP_CONTACT_GEOMS])
        self._lateral_alpha = 1.0 - np.exp(-self.model_timestep / LATERAL_FILTER_TAU)

    # ----------------------------------------------------------------- reset
    def _reset_task(self):
        m, d = self.sim.model._model, self.sim.data._data
        rng = self.rng
        dx, dy = CABINET_POS_RANGE
        self.cabinet_pos = np.array([CABINET_POS[0] + rng.uniform(-dx, dx), CABINET_POS[1] + rng.uniform(-dy, dy),
                                     TABLE_TOP_Z])
        self.cabinet_yaw = CABINET_YAW + float(rng.uniform(-self.cabinet_yaw_range, self.cabinet_yaw_range))
        m.body_pos[self.cabinet_body_id] = self.cabinet_pos
        m.body_quat[self.cabinet_body_id] = (np.cos(self.cabinet_yaw / 2), 0.0, 0.0, np.sin(self.cabinet_yaw / 2))
        self.breakaway_force = float(rng.uniform(*self.breakaway_force_range))
        self.kinetic_friction = float(rng.uniform(*self.kinetic_friction_range))
        self.lateral_force = 0.0
        self.jammed = False
        self._axis = -np.array([np.cos(self.cabinet_yaw), np.sin(self.cabinet_yaw), 0.0])
        d.qpos[self.drawer_qpos_adr] = 0.0
        d.qvel[self.drawer_dof_adr] = 0.0
        m.dof_frictionloss[self.drawer_dof_adr] = self.breakaway_force
        pos_err, ang_err = self.perception_error(3, 1)
        self._pos_error, self._yaw_error = pos_err, float(ang_err[0])
        # Start pose: gripper horizontal, facing the cabinet, open.
        start = np.asarray(START_TCP_POS) + rng.uniform(-START_POS_RANGE, START_POS_RANGE, 3)
        yaw = rng.uniform(-START_YAW_RANGE, START_YAW_RANGE)
        d.qpos[self.arm_qpos_idx] = HORIZONTAL_SEED_QPOS
        # set_arm_to_tcp_pose refreshes only mj_kinematics, so its Jacobian stays that of the last full
        # forward pass: compute it at the seed, close to the start pose, or the IK fails.
        mujoco.mj_forward(m, d)
        self.set_arm_to_tcp_pose(start, grasp_quat(CABINET_YAW + yaw))
        d.qpos[self.finger_qpos_idx] = START_WIDTH / 2
        d.ctrl[self.gripper_actuator_id] = START_WIDTH / 2
        mujoco.mj_forward(m, d)
        self.handle_start = d.site_xpos[self.handle_site_id].copy()

    # ------------------------------------------------------------------ physics
    def drawer_axis(self):
        """Unit opening direction of the drawer (world): -x of the cabinet frame."""
        return self._axis.copy()

    def drawer_opening(self):
        """How far the drawer is pulled out (m): the slide joint's position."""
        return float(self.sim.data.qpos[self.drawer_qpos_adr])

    def _lateral_load(self):
        """|F_lat|: contact force on the drawer orthogonal to its axis (N), this substep."""
        # cfrc_ext (torque, force) holds the contact forces on each body; MuJoCo fills it every
        # step because the gripper's force/torque sensors need it.
        force = self.sim.data._data.cfrc_ext[self.drawer_body_id, 3:]
        lateral = force - (force @ self._axis) * self._axis
        return float(np.sqrt(lateral @ lateral))

    def drawer_friction(self):
        """Coulomb friction (N) of the slide for the current opening, lateral load and jam state."""
        if self.jammed:
            return JAM_FRICTION
        base = self.breakaway_force if self.drawer_opening() < DETENT_TRAVEL else self.kinetic_friction
        return base + self.binding_coeff * self.lateral_force

    def _physics_substep(self):
        self.lateral_force += self._lateral_alpha * (self._lateral_load() - self.lateral_force)
        if self.lateral_force > self.jam_force:
            self.jammed = True
        elif self.lateral_force < JAM_RELEASE_RATIO * self.jam_force:
            self.jammed = False
        self.sim.model._model.dof_frictionloss[self.drawer_dof_adr] = self.drawer_friction()

    # ------------------------------------------------------------ perception
    def _perceived_object_state(self):
        # What a camera-based pose estimate gives: the handle's position and the cabinet's yaw, with
        # this episode's error; no friction, detent or jam parameters.
        yaw = self.cabinet_yaw + self._yaw_error
        return OrderedDict(
            handle_pos=self.sim.data.site_xpos[self.handle_site_id] + self._pos_error,
            cabinet_yaw=np.array([np.cos(yaw), np.sin(yaw)]),
        )

    def task_geometry(self):
        geometry = super().task_geometry()
        geometry.update(
            handle_pos=[float(v) for v in self.handle_start],
            drawer_axis=[float(v) for v in self.drawer_axis()],
            cabinet_pos=[float(v) for v in self.cabinet_pos],
            cabinet_yaw=float(self.cabinet_yaw),
            handle_width=float(HANDLE_WIDTH),
            detent_travel=float(DETENT_TRAVEL),
            success_opening=float(self.success_opening),
        )
        return geometry

    # --------------------------------------------------------------- success
    def handle_grasped(self):
        """Both finger pads touch the handle bar."""
        d = self.sim.data._data
        if d.ncon == 0:
            return False
        geoms = d.contact.geom[: d.ncon]
        on_handle = np.any(geoms == self.handle_geom_id, axis=1)
        other = np.where(geoms[:, 0] == self.handle_geom_id, geoms[:, 1], geoms[:, 0])[on_handle]
        return bool(np.all(np.isin(self.pad_geom_ids, other)))

    def _check_success(self):
        return self.drawer_opening() >= self.success_opening

    def evaluate(self):
        """Base dict (success, unstable) + drawer_opening (m), unlocked, lateral_force (N), jammed,
        handle_grasped, drawer_friction (N)."""
        out = super().evaluate()
        opening = self.drawer_opening()
        out.update(
            drawer_opening=opening,
            unlocked=bool(opening >= DETENT_TRAVEL),
            lateral_force=float(self.lateral_force),
            jammed=bool(self.jammed),
            handle_grasped=self.handle_grasped(),
            drawer_friction=float(self.drawer_friction()),
        )
        return out


def grasp_quat(yaw):
    """TCP orientation (xyzw) of the horizontal grasp facing a cabinet of yaw `yaw`.

    z_TCP points into the drawer front (x of the cabinet frame), x_TCP down, y_TCP = z x x, so the
    fingers close horizontally across the vertical bar. (x_TCP down keeps the wrist above the TCP;
    with x_TCP up the wrist links brush the table.)
    """
    z = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    x = np.array([0.0, 0.0, -1.0])
    return mat_to_quat(np.stack((x, np.cross(z, x), z), axis=1))


# ------------------------------------------------------------- labelling
LABEL_CLOSED_TOL = 0.004  # m: gripper width at most this above the bar's width = closed on it
LABEL_NEAR_HANDLE = 0.03  # m: the TCP is at the handle when within this of its start position
LABEL_ON_AXIS = 0.02  # m: the TCP follows the drawer while within this of the drawer's axis line
LABEL_GRASP_FORCE = 0.5  # N: with the gripper closed on the handle, |F| above this is contact
LABEL_CONTACT_FORCE = 3.0  # N: |F| above this is contact whatever the gripper does


def label_drawer(signals, geometry):
    """(contact (T,), phase (T,)) of a drawer episode from recorded signals and the true geometry.

    pick until the gripper has closed on the handle (width near the bar's width, TCP at the handle's
    start position); unlock until the TCP has moved more than the detent travel along the drawer's
    axis from where it closed; pull until that displacement reaches the success opening; done after.
    Contact: closed on the handle (TCP on the drawer's axis line) with |F| > LABEL_GRASP_FORCE, or
    |F| > LABEL_CONTACT_FORCE.
    """
    wrench = np.asarray(signals["wrench"], dtype=np.float64)
    tcp = np.asarray(signals["tcp_pose"], dtype=np.float64)[:, :3]
    width = np.asarray(signals["gripper_width"], dtype=np.float64).reshape(len(tcp), -1)[:, 0]
    handle = np.asarray(geometry["handle_pos"], dtype=np.float64)
    axis = np.asarray(geometry["drawer_axis"], dtype=np.float64)
    bar = float(geometry["handle_width"])
    rel = tcp - handle
    along = rel @ axis
    off_axis = np.linalg.norm(rel - along[:, None] * axis, axis=1)
    closed = (width <= bar + LABEL_CLOSED_TOL) & (width >= 0.5 * bar)  # not closed on nothing
    at_handle = closed & (np.linalg.norm(rel, axis=1) < LABEL_NEAR_HANDLE)
    force = np.linalg.norm(wrench[:, :3], axis=1)
    holding = closed & (off_axis < LABEL_ON_AXIS)
    contact = ((holding & (force > LABEL_GRASP_FORCE)) | (force > LABEL_CONTACT_FORCE)).astype(np.int64)
    T = len(tcp)
    phase = np.zeros(T, dtype=np.int64)
    grasp = np.flatnonzero(at_handle)
    if grasp.size == 0:
        return contact, phase
    t_grasp = int(grasp[0])
    moved = (tcp - tcp[t_grasp]) @ axis  # TCP displacement along the opening direction since the grasp

    def first(mask, start):
        idx = np.flatnonzero(mask[start:])
        return start + int(idx[0]) if idx.size else T

    t_unlocked = first(moved > float(geometry["detent_travel"]), t_grasp)
    t_open = first(moved >= float(geometry["success_opening"]), t_unlocked)
    phase[t_grasp:t_unlocked] = 1
    phase[t_unlocked:t_open] = 2
    phase[t_open:] = 3
    return contact, phase


# --------------------------------------------------------------- metrics
DRAWER_PHASES = ("pick", "unlock", "pull", "done")  # the order of DRAWER_SPEC.phases
DRAWER_METRICS = ("final_opening", "pull_lateral_force", "max_pull_lateral_force", "jammed")


def drawer_episode_metrics(evaluations, phase):
    """final_opening (m); pull_lateral_force and max_pull_lateral_force (mean and peak N over the
    pull-phase steps); jammed (1.0 if the drawer was jammed at any pull-phase step)."""
    if not evaluations:
        raise ValueError("drawer_episode_metrics needs at least one evaluate() dict")
    lateral = np.array([e["lateral_force"] for e in evaluations])
    jammed = np.array([e["jammed"] for e in evaluations])
    pull = np.asarray(phase)[: len(lateral)] == DRAWER_PHASES.index("pull")
    return {
        "final_opening": float(evaluations[-1]["drawer_opening"]),
        "pull_lateral_force": float(lateral[pull].mean()) if pull.any() else 0.0,
        "max_pull_lateral_force": float(lateral[pull].max()) if pull.any() else 0.0,
        "jammed": float(jammed[pull].any()),
    }


def make_drawer_expert(env, rng):
    """The compliant scripted expert (TaskSpec.expert)."""
    from robosuite_tasks.experts.drawer_expert import DrawerExpert

    return DrawerExpert(env, rng)


# ------------------------------------------------------------ declaration
# Channels are TCP-frame: z is the pull (TCP z points into the drawer front), yaw a twist about it;
# x, y, roll, pitch are orthogonal to the pull, where yielding relieves binding.
DRAWER_SPEC = register_task(TaskSpec(
    name="drawer",
    env="DrawerOpening",
    phases=(
        Phase("pick"),
        Phase("unlock", ("x", "y"), comply_teacher(("x", "y"))),
        Phase("pull", ("x", "y", "roll", "pitch"), comply_teacher(("x", "y", "roll", "pitch"))),
        Phase("done"),
    ),
    labeller=label_drawer,
    expert=make_drawer_expert,
    horizon=DEFAULT_HORIZON,
    metrics=DRAWER_METRICS,
    episode_metrics=drawer_episode_metrics,
    gym_id="DrawerOpening-v0",
    description="grasp a drawer's bar handle, break its detent, pull it 15 cm open without binding",
))
