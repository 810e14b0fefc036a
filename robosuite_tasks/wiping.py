"""Wiping and WipingOOD: pick a sponge and wipe the marked region of a board at a regulated normal force.

The task of the PhaForce paper's Sec. IV-B (iv)/(v): phases pick, approach, wiping, done; only
`wiping` is force-critical (corrective subspace z, teacher tracking F_z* = -12 N). WipingOOD is
the same scene with the board raised 3 cm, the height shift the paper tests at evaluation time.
"""

from collections import OrderedDict
from dataclasses import replace

import mujoco
import numpy as np
from robosuite.models.objects import BoxObject
from robosuite.utils.mjcf_utils import new_body, new_geom

from phaforce_bench.registry import register_task
from phaforce_bench.spec import Phase, TaskSpec, WIPING_FZ_TARGET, force_tracking_teacher
from robosuite_tasks.contact_env import TABLE_TOP_Z, ContactRichEnv

# ---------------------------------------------------------------- geometry (m, rad)
SPONGE_HALF_SIZE = (0.04, 0.025, 0.015)  # 8 x 5 x 3 cm; its 5 cm side lies along the fingers' closing axis
SPONGE_DENSITY = 150.0  # kg/m^3: 18 g; its 0.18 N weight, far below the 2 N contact threshold, is not declared as payload
# Against the pads and the table the sponge's own contact (priority 1) holds: grip-pad-like, firm.
SPONGE_FRICTION = (2.0, 0.02, 0.001)
SPONGE_SOLREF = (0.004, 1.0)
SPONGE_SOLIMP = (0.95, 0.99, 0.001)
# Against the board (priority 2) the contact is soft: impedance rising from 0.5 over the first 4 mm,
# the sponge gives ~2 mm at 5 N, ~3 mm at 18 N and ~3.7 mm at 48 N (a foam that stiffens as it compresses).
SPONGE_BOARD_SOLREF = (0.01, 1.0)
SPONGE_BOARD_SOLIMP = (0.5, 0.95, 0.004)
SPONGE_RGBA = (0.98, 0.78, 0.1, 1.0)
SPONGE_CENTER = (0.02, 0.17)  # nominal (x, y) on the table, beside the board
SPONGE_POS_RANGE = 0.02  # +- uniform, per axis
SPONGE_YAW_RANGE = np.deg2rad(10.0)  # +- uniform

BOARD_HALF_SIZE = (0.14, 0.10)  # 28 x 20 cm plate
BOARD_THICKNESS = 0.01
BOARD_CENTER = (0.06, -0.06)  # nominal (x, y)
BOARD_POS_RANGE = 0.02  # +- uniform, per axis
BOARD_YAW_RANGE = np.deg2rad(5.0)  # +- uniform
# The board's contact wins against the sponge's: a wiped whiteboard is slippery, the grip is not.
BOARD_FRICTION = (0.4, 0.005, 0.0001)
# Over-pressing increases friction (paper Sec. IV-B): the sliding coefficient rises linearly from 0.4 at
# 25 N (the over-pressure bound) to 1.6 at 40 N; a sponge pressed that hard sticks and is torn from the grip.
OVER_PRESS_FRICTION = 1.6
FRICTION_RISE_FORCES = (25.0, 40.0)  # N
BOARD_RGBA = (0.45, 0.62, 0.5, 1.0)  # sage green: distinct from the white table, the blue cells and the yellow sponge
RISER_RGBA = (0.35, 0.3, 0.25, 1.0)
OOD_BOARD_RAISE = 0.03  # WipingOOD: the board sits on a 3 cm riser
MAX_BOARD_RAISE = 0.10

MARKER_CELLS = (8, 6)  # cells along board x, board y
MARKER_PITCH = 0.02  # a 16 x 12 cm marked region of 2 cm cells
MARKER_CELL_HALF = 0.0085  # drawn slightly smaller than the pitch so the grid reads as cells
MARKER_THICKNESS = 0.0004  # visual only, just proud of the plate
MARKER_RGBA = (0.1, 0.25, 0.85, 1.0)
MARKER_REGION_HALF_SIZE = (MARKER_CELLS[0] * MARKER_PITCH / 2, MARKER_CELLS[1] * MARKER_PITCH / 2)

# -------------------------------------------------------------- physics and metrics
NOSLIP_ITERATIONS = 2
ERASE_FORCE_THRESHOLD = 3.0  # N: a cell is erased only under a sponge pressed harder than this
OVER_PRESSURE_FORCE = 25.0  # N, the paper's over-pressure bound
UNDER_PRESSURE_FORCE = 2.5  # N, the paper's under-pressure bound
SUCCESS_ERASED_FRACTION = 0.5  # success, and the "partial" wiping score
FULL_WIPE_FRACTION = 0.95  # wiping score 1
LIFTED_CLEARANCE = 0.005  # m: the sponge's bottom this far above the board ends the wipe
TABLE_CONTACT_Z = TABLE_TOP_Z + 0.002  # sponge bottom below this: still resting on the table

# --------------------------------------------------------------------- labeller
LABEL_CONTACT_FORCE = 2.0  # N: -F_z above this over the board is board contact
LABEL_GRASP_WIDTH_TOL = (0.02, 0.005)  # gripper width within (w_s - 20 mm, w_s + 5 mm): closed on the sponge
LABEL_LIFT_HEIGHT = 0.03  # m: the TCP this far above the sponge's resting centre has lifted it
LABEL_BOARD_MARGIN = 0.02  # m beyond the board edge still counts as over the board
LABEL_MAX_DROPOUT = 24  # control steps (1 s): a shorter loss of contact stays in `wiping`


def yaw_quat_wxyz(yaw):
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def _wrap_half_turn(angle):
    """The sponge is symmetric under a half turn: its yaw in [-pi/2, pi/2)."""
    return (angle + np.pi / 2) % np.pi - np.pi / 2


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

    Success: at least half of the cells are erased, the sponge is still held and it has been lifted clear
    of the board (the wipe is over). Wiping score: 1 with >= 95 % of the cells erased, 0.5 with >= 50 %,
    else 0 (the paper's full / partial / none).

    Args:
        board_raise: height (m, in [0, 0.1]) of the riser under the board; 0 is the demonstration height.
        erase_force_threshold: sponge-board normal force (N, > 0) above which covered cells are erased.
        **kwargs: ContactRichEnv arguments (obs_mode, stiffness, horizon, ...).
    """

    def __init__(self, board_raise=0.0, erase_force_threshold=ERASE_FORCE_THRESHOLD, horizon=720, **kwargs):
        if not (np.isfinite(board_raise) and 0.0 <= board_raise <= MAX_BOARD_RAISE):
            raise ValueError(f"board_raise={board_raise!r}: expected a height in [0, {MAX_BOARD_RAISE}] m")
        if not (np.isfinite(erase_force_threshold) and erase_force_threshold > 0.0):
            raise ValueError(f"erase_force_threshold={erase_force_threshold!r}: expected a force > 0 N")
        self.board_raise = float(board_raise)
        self.erase_force_threshold = float(erase_force_threshold)
        # Board pose and perception errors are drawn in _reset_task; defaults let evaluate() run before it.
        self.board_pos = np.array((*BOARD_CENTER, self.board_top_z))
        self.board_yaw = 0.0
        super().__init__(horizon=horizon, **kwargs)

    @property
    def board_top_z(self):
        return TABLE_TOP_Z + self.board_raise + BOARD_THICKNESS

    # ------------------------------------------------------------------ model
    def _task_objects(self):
        self.sponge = BoxObject(
            name="sponge", size=SPONGE_HALF_SIZE, density=SPONGE_DENSITY, friction=SPONGE_FRICTION,
            solref=SPONGE_SOLREF, solimp=SPONGE_SOLIMP, rgba=SPONGE_RGBA,
        )
        geom = self.sponge.get_obj().find("./geom[@name='sponge_g0']")
        geom.set("priority", "1")  # its firm contact and grip friction apply against the pads and the table
        geom.set("condim", "4")  # torsional friction: the grip resists the sponge turning under drag
        return [self.sponge]

    def _load_model(self):
        super()._load_model()
        # Friction constraints are velocity-level in MuJoCo: under a steady load a held object creeps
        # (~7 mm over a 10 s wipe here). Two no-slip iterations hold the sponge in the grip.
        self.model.root.find("option").set("noslip_iterations", str(NOSLIP_ITERATIONS))
        # The board is static: its body pose is set per episode in _reset_task (model.body_pos).
        # Collision geoms are group 0, which robosuite's cameras hide; each gets a group-1 visual twin.
        board = new_body(name="board", pos=self.board_pos)
        plate = dict(type="box", size=(*BOARD_HALF_SIZE, BOARD_THICKNESS / 2), pos=(0, 0, -BOARD_THICKNESS / 2),
                     rgba=BOARD_RGBA)
        board.append(new_geom(name="board_plate", **plate, friction=BOARD_FRICTION, solref=SPONGE_BOARD_SOLREF,
                              solimp=SPONGE_BOARD_SOLIMP, priority=2, condim=4))
        board.append(new_geom(name="board_plate_vis", **plate, contype=0, conaffinity=0, group=1))
        if self.board_raise > 0.0:
            riser = dict(type="box", size=(BOARD_HALF_SIZE[0] - 0.01, BOARD_HALF_SIZE[1] - 0.01, self.board_raise / 2),
                         pos=(0, 0, -BOARD_THICKNESS - self.board_raise / 2), rgba=RISER_RGBA)
            board.append(new_geom(name="board_riser", **riser))
            board.append(new_geom(name="board_riser_vis", **riser, contype=0, conaffinity=0, group=1))
        for i, j in np.ndindex(*MARKER_CELLS):
            board.append(new_geom(
                name=f"board_marker_{i}_{j}", type="box", size=(MARKER_CELL_HALF, MARKER_CELL_HALF, MARKER_THICKNESS / 2),
                pos=(*self._cell_center_local(i, j), MARKER_THICKNESS / 2), rgba=MARKER_RGBA,
                contype=0, conaffinity=0, group=1,
            ))
        self.model.worldbody.append(board)

    @staticmethod
    def _cell_center_local(i, j):
        return ((i - (MARKER_CELLS[0] - 1) / 2) * MARKER_PITCH, (j - (MARKER_CELLS[1] - 1) / 2) * MARKER_PITCH)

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
        self.marker_local = np.array([self._cell_center_local(i, j) for i, j in np.ndindex(*MARKER_CELLS)])
        self.erased = np.zeros(len(self.marker_geom_ids), dtype=bool)
        self.marker_world = np.zeros((len(self.marker_geom_ids), 3))
        self._contact_force = np.zeros(6)
        self._force_sum, self._force_count = 0.0, 0
        self._normal_force = 0.0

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
        m.body_quat[self.board_body_id] = yaw_quat_wxyz(self.board_yaw)
        c, s = np.cos(self.board_yaw), np.sin(self.board_yaw)
        rot = np.array([[c, -s], [s, c]])
        self.marker_world = np.column_stack((board_xy + self.marker_local @ rot.T,
                                             np.full(len(self.marker_local), self.board_top_z)))
        self.sponge_start = np.array((*sponge_xy, TABLE_TOP_Z + SPONGE_HALF_SIZE[2]))
        self.sponge_start_yaw = sponge_yaw
        self.sim.data.set_joint_qpos(self.sponge.joints[0], np.concatenate((self.sponge_start, yaw_quat_wxyz(sponge_yaw))))
        self.erased[:] = False
        m.geom_rgba[self.marker_geom_ids, 3] = MARKER_RGBA[3]
        m.geom_friction[self.board_geom_id, 0] = BOARD_FRICTION[0]
        self._force_sum, self._force_count, self._normal_force = 0.0, 0, 0.0

    # ---------------------------------------------------------------- physics
    def _sponge_board_force(self):
        """Total normal force (N) of the sponge-board contacts of the current substep."""
        d = self.sim.data._data
        n = d.ncon
        if n == 0:
            return 0.0
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        s, b = self.sponge_geom_id, self.board_geom_id
        idx = np.flatnonzero(((g1 == s) & (g2 == b)) | ((g1 == b) & (g2 == s)))
        total = 0.0
        for i in idx:
            mujoco.mj_contactForce(self.sim.model._model, d, int(i), self._contact_force)
            total += self._contact_force[0]
        return total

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
        d = self.sim.data
        rot = d.body_xmat[self.sponge_body_id].reshape(3, 3)
        local = (self.marker_world - d.body_xpos[self.sponge_body_id]) @ rot  # R^T (c - p), row-wise
        inside = (np.abs(local[:, 0]) <= SPONGE_HALF_SIZE[0]) & (np.abs(local[:, 1]) <= SPONGE_HALF_SIZE[1])
        new = inside & ~self.erased
        if new.any():
            self.erased |= new
            self.sim.model._model.geom_rgba[self.marker_geom_ids[new], 3] = 0.0  # the cameras see it erased

    def _post_action(self, action):
        # normal_force: the control period's mean over its substeps (like the wrench sample).
        self._normal_force = self._force_sum / max(self._force_count, 1)
        self._force_sum, self._force_count = 0.0, 0
        return super()._post_action(action)

    # -------------------------------------------------------------- perception
    def _perceived_object_state(self):
        """Sponge and board poses as a camera would estimate them: position (3) + yaw (cos, sin) each.

        The board's z is included (a camera sees the board roughly, here within the 2.5 mm perception error):
        the OOD shift still bites, since a policy trained at the demonstration height has only seen
        z ~ 0.81, and its nominal trajectory replayed 3 cm higher aims K_z x 3 cm = 30 N deeper. No hidden quantity
        (friction, contact softness, masses) is given; which cells are erased is seen only in the images.
        """
        d = self.sim.data
        sponge_pos = d.body_xpos[self.sponge_body_id] + self._sponge_error[0]
        rot = d.body_xmat[self.sponge_body_id].reshape(3, 3)
        sponge_yaw = _wrap_half_turn(np.arctan2(rot[1, 0], rot[0, 0]) + self._sponge_error[1][0])
        board_pos = self.board_pos + self._board_error[0]
        board_yaw = self.board_yaw + self._board_error[1][0]
        return OrderedDict(
            sponge_pos=sponge_pos,
            sponge_yaw=np.array((np.cos(sponge_yaw), np.sin(sponge_yaw))),
            board_pos=board_pos,
            board_yaw=np.array((np.cos(board_yaw), np.sin(board_yaw))),
        )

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

    # ------------------------------------------------------------- evaluation
    def _sponge_grasped(self):
        """Both finger pads touch the sponge."""
        d = self.sim.data._data
        n = d.ncon
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        touching = []
        for pad in self.pad_geom_ids:
            touching.append(bool(np.any(((g1 == pad) & (g2 == self.sponge_geom_id)) | ((g2 == pad) & (g1 == self.sponge_geom_id)))))
        return all(touching)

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
            sponge_lifted=bool(bottom >= self.board_top_z + LIFTED_CLEARANCE and bottom > TABLE_CONTACT_Z),
            wiping_score=wiping_score(erased),
        )

    def evaluate(self):
        """Per-step quantities: every metric, label check and success test reads them from here.

        normal_force: sponge-board normal force F_n (N), mean over the control period's substeps.
        erased_fraction: erased cells / 48. sponge_grasped: both pads touch the sponge.
        in_wiping_region: the sponge's centre is over the marked region. sponge_lifted: its lowest point
        is >= 5 mm above the board top (and off the table). wiping_score: 1 / 0.5 / 0 (full / partial / none).
        """
        out = super().evaluate()
        out.update(self._wipe_quantities())
        return out

    def reward(self, action=None):
        return float(self._check_success())

    def _check_success(self):
        """At least half the cells erased, the sponge still held and lifted clear of the board: the wipe is done."""
        q = self._wipe_quantities()
        return bool(q["erased_fraction"] >= SUCCESS_ERASED_FRACTION and q["sponge_grasped"] and q["sponge_lifted"])


class WipingOOD(Wiping):
    """Wiping with the board raised 3 cm on a riser (the paper's OOD condition); everything else identical."""

    def __init__(self, board_raise=OOD_BOARD_RAISE, **kwargs):
        super().__init__(board_raise=board_raise, **kwargs)


def sliding_friction(normal_force):
    """Sponge-board sliding friction coefficient at a normal force (N): 0.4 up to 25 N, rising to 1.6 at 40 N."""
    lo, hi = FRICTION_RISE_FORCES
    rise = min(max((normal_force - lo) / (hi - lo), 0.0), 1.0)
    return BOARD_FRICTION[0] + (OVER_PRESS_FRICTION - BOARD_FRICTION[0]) * rise


def wiping_score(erased_fraction):
    """The paper's wiping score: 1 fully wiped (>= 95 %), 0.5 partially (>= 50 %), 0 otherwise."""
    if erased_fraction >= FULL_WIPE_FRACTION:
        return 1.0
    if erased_fraction >= SUCCESS_ERASED_FRACTION:
        return 0.5
    return 0.0


# ------------------------------------------------------------------------ labeller
def _segments(mask):
    """(start, stop) index pairs of the runs of True in a boolean array."""
    padded = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[::2], edges[1::2]))


def label_wiping(signals, geometry):
    """Contact and phase labels of a wiping episode from recorded signals and the task geometry only.

    contact: the sponge presses on the board: -F_z > 2 N while the TCP is over the board (its x-y in the
    board frame within the plate, 2 cm margin). Phase: `pick` until the gripper has closed to about the
    sponge's width (within -20 / +5 mm) with the TCP 3 cm above the sponge's resting centre; then
    `approach`; `wiping` over each stretch of contact, bridging dropouts shorter than 1 s; `done` after
    the last contact ends (a longer dropout followed by new contact is a re-approach).

    Args:
        signals: wrench (T, 6), tcp_pose (T, 7), gripper_width (T, 1).
        geometry: the episode's `task_geometry()` dict.
    Returns:
        contact (T,) int in {0, 1}, phase (T,) int indices into ("pick", "approach", "wiping", "done").
    """
    wrench = np.asarray(signals["wrench"], dtype=np.float64)
    tcp = np.asarray(signals["tcp_pose"], dtype=np.float64)
    width = np.asarray(signals["gripper_width"], dtype=np.float64).reshape(-1)
    T = len(wrench)
    c, s = np.cos(geometry["board_yaw"]), np.sin(geometry["board_yaw"])
    d = tcp[:, :2] - np.asarray(geometry["board_pos"][:2])
    local = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
    over_board = np.all(np.abs(local) <= np.asarray(geometry["board_half_size"]) + LABEL_BOARD_MARGIN, axis=1)
    contact = (-wrench[:, 2] > LABEL_CONTACT_FORCE) & over_board

    sponge_width = 2.0 * geometry["sponge_half_size"][1]
    grasped = (width > sponge_width - LABEL_GRASP_WIDTH_TOL[0]) & (width < sponge_width + LABEL_GRASP_WIDTH_TOL[1])
    lifted = tcp[:, 2] >= geometry["sponge_pos"][2] + LABEL_LIFT_HEIGHT
    phase = np.full(T, PHASE_NAMES.index("pick"), dtype=np.int64)
    picked = np.flatnonzero(grasped & lifted)
    if len(picked) == 0:
        return contact.astype(np.int64), phase
    t0 = picked[0]
    phase[t0:] = PHASE_NAMES.index("approach")
    # Contact stretches after the pick, merged across short dropouts.
    merged = []
    for start, stop in _segments(contact[t0:]):
        start, stop = start + t0, stop + t0
        if merged and start - merged[-1][1] <= LABEL_MAX_DROPOUT:
            merged[-1] = (merged[-1][0], stop)
        else:
            merged.append((start, stop))
    for start, stop in merged:
        phase[start:stop] = PHASE_NAMES.index("wiping")
    if merged:
        phase[merged[-1][1]:] = PHASE_NAMES.index("done")
    return contact.astype(np.int64), phase


# ------------------------------------------------------------------------- metrics
WIPING_METRICS = ("wiping_score", "mean_normal_force", "over_pressure_ratio", "under_pressure_ratio")


def wiping_episode_metrics(evaluations, phase_labels):
    """The paper's wiping table entries for one episode.

    wiping_score: of the last step (1 / 0.5 / 0). Over the steps labelled `wiping`: mean_normal_force
    (F_n mean, N), over_pressure_ratio (fraction with F_n > 25 N), under_pressure_ratio (F_n < 2.5 N);
    NaN when no step is labelled `wiping`. evaluations[t] is the evaluate() dict after action t, and
    phase_labels[t] the phase of step t.
    """
    phase_labels = np.asarray(phase_labels)
    if len(evaluations) != len(phase_labels):
        raise ValueError(f"{len(evaluations)} evaluate() dicts but {len(phase_labels)} phase labels: expected one per step")
    if len(evaluations) == 0:
        raise ValueError("an episode needs at least one step to be scored")
    force = np.array([e["normal_force"] for e in evaluations], dtype=np.float64)
    wiping = force[phase_labels == PHASE_NAMES.index("wiping")]
    if len(wiping) == 0:
        nan = float("nan")
        stats = dict(mean_normal_force=nan, over_pressure_ratio=nan, under_pressure_ratio=nan)
    else:
        stats = dict(
            mean_normal_force=float(np.mean(wiping)),
            over_pressure_ratio=float(np.mean(wiping > OVER_PRESSURE_FORCE)),
            under_pressure_ratio=float(np.mean(wiping < UNDER_PRESSURE_FORCE)),
        )
    return dict(wiping_score=float(evaluations[-1]["wiping_score"]), **stats)


# ---------------------------------------------------------------------- declaration
PHASE_NAMES = ("pick", "approach", "wiping", "done")
WIPING_PHASES = (
    Phase("pick"),
    Phase("approach"),
    Phase("wiping", subspace=("z",), teacher=force_tracking_teacher(WIPING_FZ_TARGET)),  # F_z* = -12 N
    Phase("done"),
)


def make_wiping_expert(env, rng):
    from robosuite_tasks.experts.wiping_expert import WipingExpert  # the expert reads this module's geometry

    return WipingExpert(env, rng)


WIPE_ID = register_task(TaskSpec(
    name="wipe-id",
    env="Wiping",
    phases=WIPING_PHASES,
    labeller=label_wiping,
    expert=make_wiping_expert,
    horizon=720,
    env_kwargs={},
    metrics=WIPING_METRICS,
    episode_metrics=wiping_episode_metrics,
    gym_id="Wiping-v0",
    description="pick a sponge and wipe a marked board region at a regulated normal force",
))
WIPE_OOD = register_task(replace(
    WIPE_ID,
    name="wipe-ood",
    env="WipingOOD",
    env_kwargs={"board_raise": OOD_BOARD_RAISE},
    gym_id="WipingOOD-v0",
    description="wiping with the board raised 3 cm above the demonstration height",
))
