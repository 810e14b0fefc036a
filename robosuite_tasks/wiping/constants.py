"""Named geometry, randomisation, physics and thresholds of Wiping and WipingOOD (m, rad, N; numpy only)."""

import numpy as np

# Paper Sec. IV-B (iv)/(v); the phase label is an index into this tuple (the declaration lists the same).
PHASES = ("pick", "approach", "wiping", "done")
# control steps: 42 s at 24 Hz, the headroom rule's (protocol v3: >= 2x the expert's median demonstration, 502
# steps, and >= 1.3x its longest, 532; `phaforce-bench diag horizons`, results/tasks/horizons.json). 30 s before v3,
# which the slowest expert nearly filled. robosuite's own Wipe gives 50 s.
HORIZON = 1008

# ---------------------------------------------------------------- sponge
SPONGE_HALF_SIZE = (0.04, 0.025, 0.015)  # 8 x 5 x 3 cm; its 5 cm side lies along the fingers' closing axis
SPONGE_DENSITY = 150.0  # kg/m^3: 18 g; its 0.18 N weight, far under the 2 N contact threshold, is no payload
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

# ---------------------------------------------------------------- board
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

# ---------------------------------------------------------------- physics and metrics
NOSLIP_ITERATIONS = 2
ERASE_FORCE_THRESHOLD = 3.0  # N: a cell is erased only under a sponge pressed harder than this
OVER_PRESSURE_FORCE = 25.0  # N, the paper's over-pressure bound
UNDER_PRESSURE_FORCE = 2.5  # N, the paper's under-pressure bound
SUCCESS_ERASED_FRACTION = 0.5  # success, and the "partial" wiping score
FULL_WIPE_FRACTION = 0.95  # wiping score 1
LIFTED_CLEARANCE = 0.005  # m: the sponge's bottom this far above the board ends the wipe
TABLE_CONTACT_HEIGHT = 0.002  # m: a sponge bottom less than this above the table top still rests on it
LIFT_HEIGHT = 0.03  # m: the TCP this far above the sponge's resting centre has lifted it (labeller and expert)

# ---------------------------------------------------------------- labeller
LABEL_CONTACT_FORCE = 2.0  # N: -F_z above this over the board is board contact
LABEL_GRASP_WIDTH_TOL = (0.02, 0.005)  # gripper width within (w_s - 20 mm, w_s + 5 mm): closed on the sponge
LABEL_BOARD_MARGIN = 0.02  # m beyond the board edge still counts as over the board
LABEL_MAX_DROPOUT = 24  # control steps (1 s): a shorter loss of contact stays in `wiping`

# ---------------------------------------------------------------- validity figures
OPEN_LOOP_LABEL = "ID nominal replayed open loop"
TEACHER_LABEL = "ID nominal + wiping teacher as Fast corrector"

# The wiping teacher (paper Sec. IV-B): track F_z* = -12 N, i.e. F_n* = 12 N under F_z = -F_n.
WIPING_FZ_TARGET = -12.0

# The expert's gripper commands, declared as the task's gripper levels (TaskSpec.gripper_levels).
OPEN_WIDTH = 0.08  # m: 15 mm clearance each side of the 5 cm sponge
CLOSED_WIDTH = 0.0  # commanding fully closed squeezes the sponge with the gripper's full force
