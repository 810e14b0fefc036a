"""Named geometry, randomisation ranges and thresholds of the plug-in tasks (metres, radians, newtons).

Read by the env, the labeller, the metrics and the experts alike; numpy only.
"""

import numpy as np

# Paper Table I; the phase label is an index into this tuple (the declaration in spec.py lists the same).
PHASES = ("approach", "search", "recovery", "insert", "done")
# control steps (30 s): a search out to the full spiral radius plus a retry fits. The headroom rule of protocol v3
# (>= 2x the expert's median demonstration and >= 1.3x its longest; `phaforce-bench diag horizons`,
# results/tasks/horizons.json) asks no more on the charger (longest 498 steps) and 37 s on usb, whose longest of 79
# demonstrations takes 677 steps (one more of the 80 seeds needs 1394: not a demonstration at 720 or 888).
HORIZON = 720
USB_HORIZON = 888

# ---------------------------------------------------------------- plug
# Plug, in its own frame = the TCP frame when held nominally (z along the tool axis, pointing down;
# fingers close along y). The body is a little wider (x) than the 22 mm pads and as thick (y) as the
# grip; it reaches 20 mm below the TCP, 14 mm past the finger tips, so fingers never touch the socket.
PLUG_BODY_HALF = (0.016, 0.009, 0.016)
PLUG_BODY_CENTER_Z = 0.004  # body spans z = -12 mm .. +20 mm about the TCP
PLUG_BODY_BOTTOM_Z = PLUG_BODY_CENTER_Z + PLUG_BODY_HALF[2]  # the shoulder that seats on the socket top
PLUG_BODY_DENSITY = 1200.0  # kg/m^3, plastic
PIN_DENSITY = 8500.0  # kg/m^3, brass

# ---------------------------------------------------------------- socket
# Socket, in its own frame: origin on the table top below the hole centre, z up, hole long side along x.
SOCKET_HALF = (0.026, 0.020)  # outer half-size in x, y
SOCKET_HEIGHT = 0.030  # entrance plane above the table top
HOLE_EXTRA_DEPTH = 0.002  # the hole is this much deeper than the pin: the plug seats on its shoulder
CHAMFER = 0.001  # 45 deg bevel at the entrance, per side
CHAMFER_THICKNESS = 0.002  # of the thin rotated boxes that form the bevel

# ---------------------------------------------------------------- episode randomisation
SOCKET_NOMINAL_XY = (0.10, 0.0)
SOCKET_XY_RANGE = 0.04  # socket x, y uniform within +- this of the nominal point
SOCKET_YAW_RANGE = np.deg2rad(15.0)
START_XY_RANGE = 0.01  # TCP start xy offset from the socket, uniform +-
START_TIP_HEIGHT = (0.03, 0.045)  # pin tip above the entrance at the start, uniform
START_YAW_RANGE = np.deg2rad(5.0)
IN_HAND_POS_RANGE = 0.001  # plug offset in the grip along TCP x and z, uniform +-
IN_HAND_ANGLE_RANGE = np.deg2rad(1.0)  # about TCP z (yaw) and about the grip axis TCP y
GRIP_COMMAND_WIDTH = 0.0  # closed command: the finger actuator squeezes with kp * half-width (~13.5 N)

# ---------------------------------------------------------------- contact model
# Pin, plug body and socket: stiff (time constant 5 ms = 2.4 physics steps, the safe minimum at
# 1/480 s) and hard (impedance 0.99-0.999) so the pin penetrates a wall by ~0.1 mm at 18 N, well
# under the USB clearance (with d0 = 0.95 a 4-deg-off USB pin squeezed in); low plastic-on-plastic friction.
CONTACT_SOLREF = (0.005, 1.0)
CONTACT_SOLIMP = (0.99, 0.999, 0.0005, 0.5, 2.0)
PIN_FRICTION = (0.3, 0.005, 0.0001)
SOCKET_FRICTION = (0.3, 0.005, 0.0001)
PLUG_BODY_FRICTION = (0.8, 0.01, 0.0001)
# MuJoCo's soft friction lets a grasp creep under any sustained load (8 deg in 2 s at 0.05 N*m);
# the no-slip pass makes static friction hold (0.02 deg) until the Coulomb limit (~0.35 N*m).
NOSLIP_ITERATIONS = 10

# ---------------------------------------------------------------- success, teachers, entry
# Success: seated to within this depth of full and with the pin axis within this angle of the socket's.
SUCCESS_DEPTH_TOL = 0.001
SUCCESS_AXIS_TOL_DEG = 3.0
# F_z* of the insert teacher (N, F_z = -F_n): keep pushing the plug home with 8 N, above the pin's
# sliding friction in the hole (~1-2 N) and well under what makes the grasp slip (~17 N on a rim).
INSERT_FZ_TARGET = -8.0
SEARCH_SUBSPACE = ("x", "y", "yaw")  # B_search: planar alignment and the jamming torque
INSERT_SUBSPACE = ("z", "yaw")  # B_insert: push home, relieve the torque about the axis
ENTRY_DEPTH = 0.002  # pin tip this far below the entrance = entered the hole (labeller, expert)
WALL_TOLERANCE = 5e-4  # m: 5x the deepest contact penetration seen; past it the pin is inside a wall

# ---------------------------------------------------------------- labeller
CONTACT_ON_N = 2.0  # |F| above this starts a contact (free-space readings stay below ~0.3 N) ...
CONTACT_OFF_N = 1.0  # ... and below this ends it (hysteresis against noise at the threshold)
LIFT_OFF_HEIGHT = 0.0003  # out of contact with the pin tip this far above the entrance = retreating
PULL_OUT_RISE = 0.001  # m over two steps: in the hole and rising this fast = pulling out (recovery)

# ---------------------------------------------------------------- validity figures
BLIND_INSERTION_LABEL = "blind insertion (no force feedback)"
