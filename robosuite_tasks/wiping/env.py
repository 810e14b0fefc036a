"""Wiping and WipingOOD: pick a sponge and wipe the marked region of a board at a regulated normal force.

The task of the PhaForce paper's Sec. IV-B (iv)/(v). WipingOOD is the same scene with the board raised
3 cm, the height shift the paper tests at evaluation time.
"""

from collections import OrderedDict

import mujoco
import numpy as np
from numba import njit

from phaforce_bench.lib.spec import EnvParameter
from phaforce_bench.lib.geometry import quat_xyzw_to_wxyz, wrap_half_turn, yaw_to_quat
from robosuite_tasks.contact_env import TABLE_TOP_Z, ContactRichEnv, touches_all
from robosuite_tasks.wiping.constants import (
    BOARD_CENTER,
    BOARD_FRICTION,
    BOARD_HALF_SIZE,
    BOARD_POS_RANGE,
    BOARD_THICKNESS,
    BOARD_YAW_RANGE,
    ERASE_FORCE_THRESHOLD,
    FRICTION_RISE_FORCES,
    HORIZON,
    LIFTED_CLEARANCE,
    MARKER_CELLS,
    MARKER_REGION_HALF_SIZE,
    MARKER_RGBA,
    MAX_BOARD_RAISE,
    NOSLIP_ITERATIONS,
    OOD_BOARD_RAISE,
    OVER_PRESS_FRICTION,
    SPONGE_CENTER,
    SPONGE_HALF_SIZE,
    SPONGE_POS_RANGE,
    SPONGE_YAW_RANGE,
    SUCCESS_ERASED_FRACTION,
    TABLE_CONTACT_HEIGHT,
)
from robosuite_tasks.wiping.metrics import wiping_score
from robosuite_tasks.wiping.objects import board_body, cell_center_local, sponge_object


@njit(cache=True)
def _pair_normal_force(ncon, geom1, geom2, efc_address, dim, efc_force, geom_a, geom_b, pyramidal):
    """Sum of the normal forces of the active contacts between geoms a and b (compiled: it runs at every
    substep). Per contact, mj_contactForce's normal component: the sum of the pyramid's edge forces for a
    pyramidal cone, the first efc force for an elliptic one; an excluded contact (efc_address < 0) adds 0."""
    total = 0.0
    for i in range(ncon):
        g1, g2 = geom1[i], geom2[i]
        if not ((g1 == geom_a and g2 == geom_b) or (g1 == geom_b and g2 == geom_a)) or efc_address[i] < 0:
            continue
        adr = efc_address[i]
        if pyramidal and dim[i] > 1:
            normal = 0.0
            for j in range(2 * (dim[i] - 1)):
                normal += efc_force[adr + j]
        else:
            normal = efc_force[adr]
        total += normal
    return total


@njit(cache=True)
def _cells_inside(cells, p, rot, half_x, half_y, inside):
    """inside[i] = cell centre i lies in the sponge's x-y rectangle: |R^T (c - p)|_xy <= half size."""
    for i in range(cells.shape[0]):
        local_x, local_y = 0.0, 0.0  # (R^T (c - p))_x,y, rot row-major (9,); scalars: no allocation per cell
        for k in range(3):
            local_x += (cells[i, k] - p[k]) * rot[3 * k]
            local_y += (cells[i, k] - p[k]) * rot[3 * k + 1]
        inside[i] = abs(local_x) <= half_x and abs(local_y) <= half_y
    return inside


class Wiping(ContactRichEnv):
    """Pick up a sponge and wipe the marked region of a board clean, pressing neither too lightly nor too hard.

    Task: a sponge (8 x 5 x 3 cm, 18 g, soft contact) lies on the table beside a flat board (28 x 20 cm)
    whose centre carries a 16 x 12 cm grid of 48 marker cells. The robot grasps the sponge top-down, brings
    it onto the board and wipes: a cell is erased (drawn invisible, so the cameras see it go) when the
    sponge's footprint covers its centre while the sponge presses on the board with a normal force above
    `erase_force_threshold` (3 N). A light touch erases nothing; too hard a press (F_n > 25 N) counts as
    over-pressure in the episode metrics and raises the sponge-board friction (0.4 -> 1.6 at 40 N), so a
    sponge pressed far too hard sticks to the board and is dragged out of the grip.

    Randomisation: board centre +-2 cm per axis and yaw +-5 deg; sponge position +-2 cm per axis and yaw
    +-10 deg; one perception error per episode for each object (sigma 2.5 mm, 2 deg). `board_raise` lifts
    the board on a riser (WipingOOD: 3 cm) and changes nothing else: the same seed draws the same poses.

    Observation (state mode): the perceived sponge pose, the board's x-y and yaw, and the fraction of cells
    erased, which the cameras show in image mode. The board's height is left out (it is perceived, and the
    expert uses it): the state-mode analogue of a camera that sees where the board is far better than how
    high, so on WipingOOD the policy meets the paper's condition, a board 3 cm higher than its learned
    heights. A policy that sees the height meets the raised board as an input outside its training range and
    does not press on it (see docs/tasks/wipe-ood.md).

    Success: at least half of the cells are erased, the sponge is still held and it has been lifted clear
    of the board (the wipe is over). Wiping score: 1 with >= 95 % of the cells erased, 0.5 with >= 50 %,
    else 0 (the paper's full / partial / none).

    Args:
        board_raise: height (m, in [0, 0.1]) of the riser under the board; 0 is the demonstration height.
        erase_force_threshold: sponge-board normal force (N, > 0) above which covered cells are erased.
        observe_board_height: put the perceived board height in the state observation (default: left out;
            see `_perceived_object_state`).
        **kwargs: ContactRichEnv arguments (obs_mode, stiffness, horizon, ...).
    """

    PARAMETERS = (
        EnvParameter("board_raise", float, 0.0, MAX_BOARD_RAISE, "m",
                     "height of the riser under the board (0: the demonstrations')"),
        EnvParameter("erase_force_threshold", float, 0.0, unit="N", low_open=True,
                     doc="sponge-board normal force above which covered cells are erased"),
        EnvParameter("observe_board_height", bool, doc="put the perceived board height in the state observation"),
    )

    def __init__(self, board_raise=0.0, erase_force_threshold=ERASE_FORCE_THRESHOLD, observe_board_height=False,
                 horizon=HORIZON, **kwargs):
        self.observe_board_height = self.check_parameter("observe_board_height", observe_board_height)
        self.board_raise = self.check_parameter("board_raise", board_raise)
        self.erase_force_threshold = self.check_parameter("erase_force_threshold", erase_force_threshold)
        # Board pose and perception errors are drawn in _reset_task; defaults let evaluate() run before it.
        self.board_pos = np.array((*BOARD_CENTER, self.board_top_z))
        self.board_yaw = 0.0
        super().__init__(horizon=horizon, **kwargs)

    @property
    def board_top_z(self):
        return TABLE_TOP_Z + self.board_raise + BOARD_THICKNESS

    # ------------------------------------------------------------------ model
    def _load_model(self):
        super()._load_model()  # adds _task_objects()
        # Friction constraints are velocity-level in MuJoCo: under a steady load a held object creeps
        # (~7 mm over a 10 s wipe here). Two no-slip iterations hold the sponge in the grip.
        self.model.root.find("option").set("noslip_iterations", str(NOSLIP_ITERATIONS))
        # The board is static: its body pose is set per episode in _reset_task (model.body_pos).
        self.model.worldbody.append(board_body(self.board_pos, self.board_raise))

    def _task_objects(self):
        self.sponge = sponge_object()
        return [self.sponge]

    # ------------------------------------------------------------- references
    def _setup_references(self):
        super()._setup_references()
        m = self.sim.model
        self.sponge_body_id = m.body_name2id(self.sponge.root_body)
        self.sponge_geom_id = m.geom_name2id("sponge_g0")
        self.board_body_id = m.body_name2id("board")
        self.board_geom_id = m.geom_name2id("board_plate")
        self.pad_geom_ids = np.array([m.geom_name2id(n) for n in ("gripper0_right_finger_left_pad",
                                                                     "gripper0_right_finger_right_pad")])
        self.marker_geom_ids = np.array([m.geom_name2id(f"board_marker_{i}_{j}") for i, j in np.ndindex(*MARKER_CELLS)])
        self.marker_local = np.array([cell_center_local(i, j) for i, j in np.ndindex(*MARKER_CELLS)])
        self.erased = np.zeros(len(self.marker_geom_ids), dtype=bool)
        self.marker_world = np.zeros((len(self.marker_geom_ids), 3))
        self._force_sum, self._force_count = 0.0, 0
        self._normal_force = 0.0
        self._inside = np.zeros(len(self.marker_geom_ids), dtype=np.bool_)
        self._pyramidal = self.sim.model._model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL

    # ------------------------------------------------------------------ reset
    def _reset_task(self):
        rng = self.rng
        # Draw order is fixed and independent of board_raise: WipingOOD repeats Wiping's draws seed for seed.
        board_xy = np.asarray(BOARD_CENTER) + rng.uniform(-BOARD_POS_RANGE, BOARD_POS_RANGE, 2)
        self.board_yaw = float(rng.uniform(-BOARD_YAW_RANGE, BOARD_YAW_RANGE))
        sponge_xy = np.asarray(SPONGE_CENTER) + rng.uniform(-SPONGE_POS_RANGE, SPONGE_POS_RANGE, 2)
        sponge_yaw = float(rng.uniform(-SPONGE_YAW_RANGE, SPONGE_YAW_RANGE))
        self._sponge_error = self.perception_error(3, 1)
        self._board_error = self.perception_error(3, 1)

        m = self.sim.model._model
        self.board_pos = np.array((*board_xy, self.board_top_z))
        m.body_pos[self.board_body_id] = self.board_pos
        m.body_quat[self.board_body_id] = quat_xyzw_to_wxyz(yaw_to_quat(self.board_yaw))
        c, s = np.cos(self.board_yaw), np.sin(self.board_yaw)
        rot = np.array([[c, -s], [s, c]])
        self.marker_world = np.column_stack((board_xy + self.marker_local @ rot.T,
                                             np.full(len(self.marker_local), self.board_top_z)))
        self.sponge_start = np.array((*sponge_xy, TABLE_TOP_Z + SPONGE_HALF_SIZE[2]))
        self.sponge_start_yaw = sponge_yaw
        self.sim.data.set_joint_qpos(self.sponge.joints[0],
                                     np.concatenate((self.sponge_start, quat_xyzw_to_wxyz(yaw_to_quat(sponge_yaw)))))
        self.erased[:] = False
        m.geom_rgba[self.marker_geom_ids, 3] = MARKER_RGBA[3]
        m.geom_friction[self.board_geom_id, 0] = BOARD_FRICTION[0]
        self._force_sum, self._force_count, self._normal_force = 0.0, 0, 0.0

    # ---------------------------------------------------------------- physics
    def _sponge_board_force(self):
        """Total normal force (N) of the sponge-board contacts of the current substep."""
        d = self.sim.data._data
        con = d.contact
        return _pair_normal_force(d.ncon, con.geom1, con.geom2, con.efc_address, con.dim, d.efc_force,
                                  self.sponge_geom_id, self.board_geom_id, self._pyramidal)

    def _physics_substep(self):
        force = self._sponge_board_force()
        self._force_sum += force
        self._force_count += 1
        if force > self.erase_force_threshold:
            self._erase_under_sponge()
        # The next substep's sponge-board contact takes the board's friction (the board has priority).
        self.sim.model._model.geom_friction[self.board_geom_id, 0] = sliding_friction(force)

    def _erase_under_sponge(self):
        """Erase the cells whose centres lie inside the sponge's footprint (its x-y rectangle)."""
        d = self.sim.data._data
        inside = _cells_inside(self.marker_world, d.xpos[self.sponge_body_id], d.xmat[self.sponge_body_id],
                               SPONGE_HALF_SIZE[0], SPONGE_HALF_SIZE[1], self._inside)
        new = inside & ~self.erased
        if new.any():
            self.erased |= new
            self.sim.model._model.geom_rgba[self.marker_geom_ids[new], 3] = 0.0  # the cameras see it erased

    def _post_action(self, action):
        # normal_force: the control period's mean over its substeps (like the wrench sample).
        self._normal_force = self._force_sum / max(self._force_count, 1)
        self._force_sum, self._force_count = 0.0, 0
        return super()._post_action(action)

    # ------------------------------------------------------- perception, geometry
    def _perceived_object_state(self):
        """Sponge and board poses as a camera would estimate them, and how much of the board is wiped.

        Poses: position (sponge: 3; board: x-y 2 and top height 1) + yaw (cos, sin), with this episode's
        perception error. `erased_fraction` is the share of cells the cameras see erased (robosuite's Wipe
        observes its `proportion_wiped` the same way): without it a state-mode policy cannot tell that the
        wipe is over, and the demonstrations lift the sponge only then.

        The board's height is perceived (the expert aims its probing descent with it) but is not part of the
        `object_state` observation unless `observe_board_height`: a camera estimates a height far more
        coarsely than x-y, the demonstrations hold it constant (the perception error only), and a policy
        that sees it meets the raised board as an input far outside its training range (see the class
        docstring). Hidden,
        the policy meets Wipe-OOD as the paper's vision policy does: its learned heights are 3 cm too deep.
        No hidden quantity (friction, contact softness, masses) is given.
        """
        d = self.sim.data
        sponge_pos = d.body_xpos[self.sponge_body_id] + self._sponge_error[0]
        rot = d.body_xmat[self.sponge_body_id].reshape(3, 3)
        # The sponge is symmetric under a half turn: its yaw in [-pi/2, pi/2).
        sponge_yaw = wrap_half_turn(np.arctan2(rot[1, 0], rot[0, 0]) + self._sponge_error[1][0])
        board_pos = self.board_pos + self._board_error[0]
        board_yaw = self.board_yaw + self._board_error[1][0]
        return OrderedDict(
            sponge_pos=sponge_pos,
            sponge_yaw=np.array((np.cos(sponge_yaw), np.sin(sponge_yaw))),
            board_xy=board_pos[:2],
            board_height=board_pos[2:],
            board_yaw=np.array((np.cos(board_yaw), np.sin(board_yaw))),
            erased_fraction=np.array((np.mean(self.erased),)),
        )

    def _unobserved_state_keys(self):
        return () if self.observe_board_height else ("board_height",)

    def task_geometry(self):
        geometry = super().task_geometry()
        geometry.update(
            board_pos=[float(v) for v in self.board_pos],  # centre of the board's top face
            board_yaw=float(self.board_yaw),
            board_half_size=[float(v) for v in BOARD_HALF_SIZE],
            board_raise=self.board_raise,
            marker_region_half_size=[float(v) for v in MARKER_REGION_HALF_SIZE],
            sponge_half_size=[float(v) for v in SPONGE_HALF_SIZE],
            sponge_pos=[float(v) for v in self.sponge_start],  # resting on the table
            sponge_yaw=float(self.sponge_start_yaw),
        )
        return geometry

    # ------------------------------------------------------------ quantities
    def _sponge_grasped(self):
        """Both finger pads touch the sponge."""
        return touches_all(self.sim.data._data, self.sponge_geom_id, self.pad_geom_ids)

    def _sponge_board_frame(self):
        """Sponge centre (x, y) in the board frame, and the height of its lowest corner above the board top."""
        d = self.sim.data
        p = d.body_xpos[self.sponge_body_id]
        c, s = np.cos(self.board_yaw), np.sin(self.board_yaw)
        dx, dy = p[0] - self.board_pos[0], p[1] - self.board_pos[1]
        local = np.array((c * dx + s * dy, -s * dx + c * dy))
        rot = d.body_xmat[self.sponge_body_id].reshape(3, 3)
        bottom = p[2] - np.abs(rot[2]) @ np.asarray(SPONGE_HALF_SIZE)
        return local, bottom

    def _wipe_quantities(self):
        local, bottom = self._sponge_board_frame()
        erased = float(np.mean(self.erased))
        return OrderedDict(
            normal_force=float(self._normal_force),
            erased_fraction=erased,
            sponge_grasped=self._sponge_grasped(),
            in_wiping_region=bool(np.all(np.abs(local) <= MARKER_REGION_HALF_SIZE)),
            sponge_lifted=bool(bottom >= self.board_top_z + LIFTED_CLEARANCE
                               and bottom > TABLE_TOP_Z + TABLE_CONTACT_HEIGHT),
            wiping_score=wiping_score(erased),
        )

    # --------------------------------------------------------------- success
    def _check_success(self):
        """At least half the cells erased, the sponge still held and lifted clear of the board: the wipe is done."""
        return self._wiped(self._wipe_quantities())

    @staticmethod
    def _wiped(q):
        """Success from the wipe quantities."""
        return bool(q["erased_fraction"] >= SUCCESS_ERASED_FRACTION and q["sponge_grasped"] and q["sponge_lifted"])

    def evaluate(self):
        """Per-step quantities: every metric, label check and success test reads them from here.

        normal_force: sponge-board normal force F_n (N), mean over the control period's substeps.
        erased_fraction: erased cells / 48. sponge_grasped: both pads touch the sponge.
        in_wiping_region: the sponge's centre is over the marked region. sponge_lifted: its lowest point
        is >= 5 mm above the board top (and off the table). wiping_score: 1 / 0.5 / 0 (full / partial / none).
        """
        q = self._wipe_quantities()
        return self._evaluation(self._wiped(q), q)


class WipingOOD(Wiping):
    """Wiping with the board raised 3 cm on a riser (the paper's OOD condition); everything else identical.

    Task, randomisation and success as in `Wiping`: the same seed draws the same poses and errors; only
    the board (and what it carries) sits OOD_BOARD_RAISE higher.
    """

    def __init__(self, board_raise=OOD_BOARD_RAISE, **kwargs):
        super().__init__(board_raise=board_raise, **kwargs)


def sliding_friction(normal_force):
    """Sponge-board sliding friction coefficient at a normal force (N): 0.4 up to 25 N, rising to 1.6 at 40 N."""
    lo, hi = FRICTION_RISE_FORCES
    rise = min(max((normal_force - lo) / (hi - lo), 0.0), 1.0)
    return BOARD_FRICTION[0] + (OVER_PRESS_FRICTION - BOARD_FRICTION[0]) * rise
