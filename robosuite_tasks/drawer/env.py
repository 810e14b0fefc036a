"""DrawerOpening: grasp a drawer's handle, break its detent, pull it open without binding.

The gripper grasps the handle horizontally with its TCP z axis pointing into the drawer front along
the drawer's axis, so pulling is a motion along -z_TCP and the TCP-frame channels x, y, roll and
pitch are exactly the directions orthogonal to the pull: the ones where compliance relieves binding.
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

from collections import OrderedDict

import mujoco
import numpy as np
from numba import njit

from phaforce_bench.lib.checks import check_range
from phaforce_bench.lib.spec import EnvParameter
from phaforce_bench.lib.geometry import quat_xyzw_to_wxyz, yaw_to_quat
from robosuite_tasks.contact_env import TABLE_TOP_Z, ContactRichEnv, touches_all
from robosuite_tasks.drawer.constants import (
    BINDING_COEFF,
    BREAKAWAY_FORCE_RANGE,
    CABINET_POS,
    CABINET_POS_RANGE,
    CABINET_YAW,
    CABINET_YAW_RANGE,
    DETENT_TRAVEL,
    DRAWER_TRAVEL,
    GRASP_CONTACT_GEOMS,
    HANDLE_WIDTH,
    HORIZON,
    HORIZONTAL_SEED_QPOS,
    JAM_FORCE,
    JAM_FRICTION,
    JAM_RELEASE_RATIO,
    KINETIC_FRICTION_RANGE,
    LATERAL_FILTER_TAU,
    START_POS_RANGE,
    START_TCP_POS,
    START_WIDTH,
    START_YAW_RANGE,
    SUCCESS_OPENING,
)
from robosuite_tasks.drawer.grasp import grasp_quat
from robosuite_tasks.drawer.objects import CabinetObject, mjcf_floats


@njit(cache=True)
def _orthogonal_norm(cfrc, axis):
    """|f - (f . axis) axis| of the force part f = cfrc[3:] of a body's cfrc_ext row (compiled: every substep)."""
    along = cfrc[3] * axis[0] + cfrc[4] * axis[1] + cfrc[5] * axis[2]
    total = 0.0
    for a in range(3):
        lateral = cfrc[3 + a] - along * axis[a]
        total += lateral * lateral
    return np.sqrt(total)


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
        success_opening: opening (m) that counts as success, in (DETENT_TRAVEL, DRAWER_TRAVEL].
        breakaway_force_range: (low, high) N of the detent's breakaway force, in [0, 100].
        kinetic_friction_range: (low, high) N of the friction past the detent, in [0, 50].
        binding_coeff: mu_bind, N of friction per N of lateral load, in [0, 10].
        jam_force: lateral load (N) that jams the drawer, in (0, 1000].
        cabinet_yaw_range: +- yaw (rad) of the cabinet per episode, in [0, 0.35].
    """

    # The (low, high) ranges are left undeclared (an ordered pair is no EnvParameter): __init__ checks them.
    PARAMETERS = (
        EnvParameter("success_opening", float, DETENT_TRAVEL, DRAWER_TRAVEL, "m", "opening that counts as success",
                     low_open=True),
        EnvParameter("binding_coeff", float, 0.0, 10.0, "N/N", "mu_bind, friction per N of lateral load"),
        EnvParameter("jam_force", float, 0.0, 1000.0, "N", "lateral load that jams the drawer", low_open=True),
        EnvParameter("cabinet_yaw_range", float, 0.0, 0.35, "rad", "+- yaw of the cabinet per episode"),
    )

    def __init__(
        self,
        robots="Rizon4s",
        success_opening=SUCCESS_OPENING,
        breakaway_force_range=BREAKAWAY_FORCE_RANGE,
        kinetic_friction_range=KINETIC_FRICTION_RANGE,
        binding_coeff=BINDING_COEFF,
        jam_force=JAM_FORCE,
        cabinet_yaw_range=CABINET_YAW_RANGE,
        horizon=HORIZON,
        **kwargs,
    ):
        self.success_opening = self.check_parameter("success_opening", success_opening)
        self.breakaway_force_range = check_range("breakaway_force_range", breakaway_force_range, 0.0, 100.0, "N")
        self.kinetic_friction_range = check_range("kinetic_friction_range", kinetic_friction_range, 0.0, 50.0, "N")
        self.binding_coeff = self.check_parameter("binding_coeff", binding_coeff)
        self.jam_force = self.check_parameter("jam_force", jam_force)
        self.cabinet_yaw_range = self.check_parameter("cabinet_yaw_range", cabinet_yaw_range)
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
    def _load_model(self):
        super()._load_model()  # adds _task_objects()
        root = self.cabinet.get_obj()
        root.set("pos", mjcf_floats(self.cabinet_pos))
        root.set("quat", mjcf_floats(quat_xyzw_to_wxyz(yaw_to_quat(self.cabinet_yaw))))

    def _task_objects(self):
        self.cabinet = CabinetObject("cabinet")
        return [self.cabinet]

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
        m.body_quat[self.cabinet_body_id] = quat_xyzw_to_wxyz(yaw_to_quat(self.cabinet_yaw))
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
        return float(self.sim.data._data.qpos[self.drawer_qpos_adr])  # raw MjData: no wrapper lookup

    def _lateral_load(self):
        """|F_lat|: contact force on the drawer orthogonal to its axis (N), this substep."""
        # cfrc_ext (torque, force) holds the contact forces on each body; MuJoCo fills it every
        # step because the gripper's force/torque sensors need it.
        return _orthogonal_norm(self.sim.data._data.cfrc_ext[self.drawer_body_id], self._axis)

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

    # ------------------------------------------------------- perception, geometry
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
        return touches_all(self.sim.data._data, self.handle_geom_id, self.pad_geom_ids)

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
