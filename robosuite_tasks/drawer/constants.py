"""Named geometry, placement, physics and thresholds of DrawerOpening (metres, radians, newtons; numpy only).

Cabinet frame C: origin at the centre of the cabinet's front face on the table top, x_C into the
cabinet (front to back), z_C up. The drawer opens along -x_C. Sizes named HALF are half-sizes.
"""

import numpy as np

# Paper Sec. IV-B; the phase label is an index into this tuple (the declaration in spec.py lists the same).
PHASES = ("pick", "unlock", "pull", "done")
# control steps: 18 s at 24 Hz, the headroom rule's (protocol v3: >= 2x the expert's median demonstration, 213
# steps, and >= 1.3x its longest, 224; `phaforce-bench diag horizons`, results/tasks/horizons.json). 15 s before v3.
HORIZON = 432
# Corrective subspaces, TCP frame: z is the pull (TCP z points into the drawer front), yaw a twist about
# it; x, y, roll, pitch are orthogonal to the pull, where yielding relieves binding.
UNLOCK_SUBSPACE = ("x", "y")
PULL_SUBSPACE = ("x", "y", "roll", "pitch")

# ---------------------------------------------------------------- cabinet and drawer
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

# ---------------------------------------------------------------- placement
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

# ---------------------------------------------------------------- physics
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

# ---------------------------------------------------------------- success, grasp
SUCCESS_OPENING = 0.15  # m: the drawer counts as open from here
GRASP_CONTACT_GEOMS = ("finger_left_pad", "finger_right_pad")
CLOSED_TOL = 0.004  # m: gripper width at most this above the bar's width = closed on it (labeller and expert)

# ---------------------------------------------------------------- labeller
LABEL_NEAR_HANDLE = 0.03  # m: the TCP is at the handle when within this of its start position
LABEL_ON_AXIS = 0.02  # m: the TCP follows the drawer while within this of the drawer's axis line
LABEL_GRASP_FORCE = 0.5  # N: with the gripper closed on the handle, |F| above this is contact
LABEL_CONTACT_FORCE = 3.0  # N: |F| above this is contact whatever the gripper does

# ---------------------------------------------------------------- validity figures
STIFF_PULL_LABEL = "stiff pull (no lateral compliance)"

# The expert's gripper commands, declared as the task's gripper levels (TaskSpec.gripper_levels).
OPEN_WIDTH = 0.045  # m: 12.5 mm clearance each side of the 20 mm bar (5 sigma of the perception error)
