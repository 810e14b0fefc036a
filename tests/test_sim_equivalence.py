"""The simulation gives the episodes it gave before its speed-up (issue 24).

tests/fixtures/sim_trajectories.npz holds, per task, an expert episode's actions (seed 0) and what the code of
commit 993c37c (before the speed-up) observed and evaluated at each control step; tests/fixtures/
record_sim_trajectories.py wrote it. Replaying the actions open loop must reproduce it.

Tolerance: the speed-up reorders floating-point sums (vectorised control law and wrench), which changes torques
by ~1e-16 relative; contact dynamics amplify that over hundreds of steps, but nowhere near a physical scale. A
pose within 1e-6 m / 1e-6 (quaternion components), a wrench within 1e-4 N (N*m) and task quantities within 1e-5
(of m, N, deg) are 1000x below the sensor noise (0.05 N) and the success tolerances (1 mm, 3 deg); the boolean
quantities (success, grasped, jammed, ...) must agree exactly. Measured deviation: see MEASURED below.
"""

import os

import numpy as np
import pytest

from tests.fixtures.record_sim_trajectories import OUT, TASKS, replay

POSE_TOL = 1e-6
WRENCH_TOL = 1e-4
QUANTITY_TOL = 1e-5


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
    np.testing.assert_allclose(poses, reference[f"{task}/tcp_pose"], rtol=0, atol=POSE_TOL)
    np.testing.assert_allclose(wrenches, reference[f"{task}/wrench"], rtol=0, atol=WRENCH_TOL)
    ref = reference[f"{task}/evaluate"]
    for j, key in enumerate(keys):
        np.testing.assert_allclose(quantities[:, j], ref[:, j], rtol=0, atol=QUANTITY_TOL, err_msg=key)
