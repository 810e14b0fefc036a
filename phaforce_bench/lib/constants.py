"""Constants of the benchmark's interfaces, defined once: every layer imports them from here.

The robot side (robosuite_tasks) and the policy side (phaforce_bench, baselines) agree on these, so
they live in the library layer rather than in either plug-in.
"""

CONTROL_FREQ = 24  # f_c, Hz: actions, wrench samples, the Fast corrector
PLAN_FREQ = 6  # f_s, Hz: the Slow planner
CONTROL_DT = 1.0 / CONTROL_FREQ  # s, one control period
# Evaluation protocol v3: a trial succeeds when the task's success condition has held for SUCCESS_HOLD_S, and the
# episode ends there (robomimic's terminate_on_success, LIBERO's done at _check_success, robosuite's Wipe).
SUCCESS_HOLD_S = 0.5
SUCCESS_HOLD_STEPS = round(SUCCESS_HOLD_S * CONTROL_FREQ)  # 12 control steps at f_c
ACTION_DIM = 8  # env action a_t: position (3) + quaternion xyzw (4) + gripper width (1)
POLICY_ACTION_DIM = 10  # policy action space: position (3) + rot6d (6) + gripper width (1)
GRIPPER_WIDTH_RANGE = (0.0, 0.10)  # m, finger opening of the Grav-like gripper
WRENCH_WINDOW = 36  # H_w: wrench-history length in control steps (1.5 s)
SIGNAL_KEYS = ("wrench", "tcp_pose", "gripper_width")  # the per-step signals every labeller reads
DEFAULT_CAMERAS = ("wrist", "left", "right")  # public camera names, in the paper's order
OBS_MODES = ("image", "state")
# What the planner's proprio s_t says of the gripper: its measured opening, nothing, or one bit: "binary", the
# measured width below the task's TaskSpec.gripper_held_below (closed, on the object or on nothing), or "grasp_window",
# the width between TaskSpec.gripper_held_above and gripper_held_below (the fingers on an object of the task's size;
# off again once they close past it, on nothing).
GRIPPER_OBS = ("width", "none", "binary", "grasp_window")


def proprio_dim(gripper_obs):
    """Size of s_t: position (3) + rot6d (6) [+ width or the holding bit (1)]."""
    if gripper_obs not in GRIPPER_OBS:
        raise ValueError(f"gripper_obs={gripper_obs!r}: expected one of {GRIPPER_OBS}")
    return 9 + (gripper_obs != "none")
