"""The task's numbers, in one place: read by the env, the expert, the labeller and the declaration (numpy only)."""

PRESS_POINT = (0.15, 0.0)  # m, the press point's centre (x, y) in the world, on the table top
PRESS_RANGE = 0.03  # m, the press point is drawn +-PRESS_RANGE in x and y around PRESS_POINT
START_HEIGHT = 0.09  # m, TCP above the press point at reset
PRESS_FORCE = 10.0  # N, the target normal force F_n
PRESS_TOLERANCE = 3.0  # N, |F_n - PRESS_FORCE| counted as on target
PRESS_HOLD_STEPS = 12  # control steps on target for success (0.5 s at 24 Hz)
CONTACT_THRESHOLD = 2.0  # N, F_n above which the labeller and the expert call it contact
EXPERT_STIFFNESS_Z = 1000.0  # N/m, the controller's default K_z: a target 1 cm below contact presses 10 N
HORIZON = 168  # control steps (7 s): twice the expert's median demonstration, in whole seconds (diag horizons)
PHASES = ("approach", "press", "done")  # the phase label is an index into this tuple, in the declaration's order
