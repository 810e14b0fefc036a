"""The simulation gives the episodes it gave before its speed-up (issue 24).

tests/fixtures/sim_trajectories.npz holds, per task, an expert episode's actions (seed 0) and what the code of
commit 1b5d990 (before the speed-up) observed and evaluated at each control step; tests/fixtures/
record_sim_trajectories.py wrote it. Replaying the actions open loop must reproduce it.

Tolerance. The speed-up evaluates the same formulas in another order (compiled loops instead of numpy's BLAS
calls), which changes torques and readings by ~1e-16 relative. Free motion keeps that size: before the first
contact (step 60 of every episode here) and over the whole drawer episode, poses agree within 1e-9 m and
wrenches within 1e-9 N (measured: 1e-15, 1e-12). Stiff contact with stick-slip (the plug in its socket, the
sponge on the board) is chaotic and amplifies it: the old code itself, with its arm's first joint velocity
changed at the reset by a rounding-sized 1e-16 .. 1e-13 rad/s (six kicks), departs from its own recording by
up to 4.9e-5 m in pose and 0.44 N in wrench on charger and usb (6e-6 m, 6e-3 N on wipe-id), on a few discrete
branches (stick-slip events); the new code lands on one of those very branches (4.9e-5 m, 0.44 N on charger).
So after contact the check is at a physical scale, 4x above that chaos and 5x below what a task resolves:
pose and lengths within 2e-4 m (quaternion components 2e-4; the tasks' success tolerances are 1 mm and
more), angles within 0.2 deg (3 deg), wrench and forces within 2 N (the sensor's own noise is 0.05 N per
sample, contact forces 10-40 N), the erased fraction within one cell of 48; every boolean quantity (success,
grasped, jammed, in the wall, ...) and the wiping score must agree at every step. (`penetration`, a few
microns of contact depth, is contact detail at the chaos scale itself: checked at the length scale only.)
"""

import os

import numpy as np
import pytest

from tests.fixtures.record_sim_trajectories import OUT, TASKS, replay

FREE_MOTION_STEPS = 60  # every recorded episode is in free motion (no tool contact) up to here
FREE_MOTION_TOL = 1e-9  # m, N: rounding-sized
POSE_TOL = 2e-4  # m and quaternion components, after contact
WRENCH_TOL = 2.0  # N and N*m, after contact
LENGTH_TOL, ANGLE_TOL, FORCE_TOL = 2e-4, 0.2, 2.0  # m, deg, N: the task quantities after contact
QUANTITY_TOL = {
    **dict.fromkeys(("insertion_depth", "full_depth", "depth_error", "lateral_error", "penetration",
                     "in_hand_shift", "drawer_opening"), LENGTH_TOL),
    **dict.fromkeys(("axis_angle_error", "yaw_error", "in_hand_rotation"), ANGLE_TOL),
    **dict.fromkeys(("lateral_force", "drawer_friction", "normal_force"), FORCE_TOL),
    "erased_fraction": 1.0 / 48 + 1e-9,  # one marker cell
    "wiping_score": 0.0,
}


@pytest.fixture(scope="module")
def reference():
    if not os.path.exists(OUT):
        pytest.fail(f"{OUT} is missing: it is recorded once, by tests/fixtures/record_sim_trajectories.py")
    return np.load(OUT)


@pytest.mark.parametrize("task", TASKS)
def test_the_simulation_reproduces_the_recorded_episode(task, reference):
    from phaforce_bench.core.registry import get_task

    env = get_task(task).make_env()
    try:
        poses, wrenches, quantities, keys = replay(env, reference[f"{task}/actions"])
    finally:
        env.close()
    assert keys == list(reference[f"{task}/evaluate_keys"])
    ref_pose, ref_wrench, ref = (reference[f"{task}/{k}"] for k in ("tcp_pose", "wrench", "evaluate"))
    free = slice(None) if task == "drawer" else slice(FREE_MOTION_STEPS)  # the drawer never amplifies it
    np.testing.assert_allclose(poses[free], ref_pose[free], rtol=0, atol=FREE_MOTION_TOL)
    np.testing.assert_allclose(wrenches[free], ref_wrench[free], rtol=0, atol=FREE_MOTION_TOL)
    np.testing.assert_allclose(poses, ref_pose, rtol=0, atol=POSE_TOL)
    np.testing.assert_allclose(wrenches, ref_wrench, rtol=0, atol=WRENCH_TOL)
    for j, key in enumerate(keys):
        if key in QUANTITY_TOL:
            np.testing.assert_allclose(quantities[:, j], ref[:, j], rtol=0, atol=QUANTITY_TOL[key], err_msg=key)
        else:  # a boolean quantity: exactly
            assert np.all(np.isin(ref[:, j], (0.0, 1.0))), f"{key}: not boolean; give it a tolerance"
            np.testing.assert_array_equal(quantities[:, j], ref[:, j], err_msg=key)
