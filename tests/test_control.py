"""24 Hz absolute TCP-pose control through the Cartesian impedance controller."""

import numpy as np
import pytest

from phaforce_bench.lib.geometry import quat_multiply, quat_to_axis_angle, quat_inverse, axis_angle_to_quat
from tests.conftest import hold_action, make_env, run

FINGERTIP_BELOW_TCP = 0.006  # the closed pads end 6 mm past the TCP
TABLE_TOP_Z = 0.8


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_5cm_step_in_free_space_is_tracked_to_2mm_within_1s(env, axis):
    env.reset(seed=0)
    a = hold_action(env, 0.08)
    a[axis] += 0.05
    run(env, a, 24)  # 24 control steps = 1 s
    err = np.linalg.norm(env.tcp_pose()[0] - a[:3])
    assert err < 2e-3


def test_a_10_degree_yaw_step_is_tracked_to_1_degree_within_1s(env):
    env.reset(seed=0)
    a = hold_action(env, 0.08)
    a[3:7] = quat_multiply(a[3:7], axis_angle_to_quat([0, 0, np.deg2rad(10)]))
    run(env, a, 24)
    q_err = quat_multiply(a[3:7], quat_inverse(env.tcp_pose()[1]))
    assert np.rad2deg(np.linalg.norm(quat_to_axis_angle(q_err))) < 1.0


def press(env, depth):
    """Lower the closed gripper to a target `depth` below first contact; return (F_z, TCP z, target z)."""
    env.reset(seed=0)
    pos, quat = env.tcp_pose()
    z_contact = TABLE_TOP_Z + FINGERTIP_BELOW_TCP
    z_target = z_contact - depth
    for z in np.linspace(pos[2], z_target, 72):
        run(env, np.concatenate(([pos[0], pos[1], z], quat, [0.0])), 1)
    obs = run(env, np.concatenate(([pos[0], pos[1], z_target], quat, [0.0])), 48)
    return obs["wrench"][2], env.tcp_pose()[0][2], z_target


@pytest.mark.parametrize("kz", [1000.0, 2500.0])
def test_pressing_1cm_into_the_table_gives_the_force_of_the_stated_stiffness(kz):
    env = make_env(stiffness=(1000.0, 1000.0, kz, 60.0, 60.0, 60.0), wrench_noise_std=(0.0, 0.0))
    fz, z_tcp, z_target = press(env, 0.01)
    # Steady state of the impedance law: F_n = K_z * (z_tcp - z_target) ...
    assert -fz == pytest.approx(kz * (z_tcp - z_target), rel=0.05)
    # ... and with a near-rigid table the TCP stops at the surface, so F_n ~ K_z * 1 cm.
    assert -fz == pytest.approx(kz * 0.01, rel=0.15)


@pytest.mark.parametrize("width", [0.1, 0.0, 0.035])
def test_the_gripper_reaches_the_commanded_width_within_1mm(env, width):
    env.reset(seed=0)
    obs = run(env, hold_action(env, width), 24)
    assert obs["gripper_width"].shape == (1,)
    assert obs["gripper_width"][0] == pytest.approx(width, abs=1e-3)


def test_targets_are_interpolated_across_the_substeps_of_a_control_period(env):
    env.reset(seed=0)
    a = hold_action(env, 0.08)
    start = a[:3].copy()
    a[0] += 0.01
    env.step(a)
    cmds = env.controller._pos_cmds
    assert cmds.shape == (env.n_substeps, 3)
    np.testing.assert_allclose(cmds[-1], a[:3])
    np.testing.assert_allclose(np.diff(cmds[:, 0]), 0.01 / env.n_substeps)
    np.testing.assert_allclose(cmds[0], start + (a[:3] - start) / env.n_substeps)


def test_a_slightly_non_unit_quaternion_is_normalised(env):
    env.reset(seed=0)
    a = hold_action(env)
    a[3:7] *= 1.004
    _, quat, _ = env.parse_action(a)
    assert np.linalg.norm(quat) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "index, value, match",
    [
        (3, np.nan, "quaternion"),
        (slice(3, 7), 0.0, "quaternion"),
        (slice(3, 7), 0.75, "quaternion"),  # norm 1.5
        (7, 0.12, r"gripper width 0\.12.*\[0\.0, 0\.1\]"),
        (7, -0.01, r"gripper width -0\.01"),
        (0, np.nan, "position"),
        (0, 100.0, "position"),  # a unit error (cm for m), not a pose
    ],
)
def test_bad_actions_are_rejected_with_an_error_naming_the_value(env, index, value, match):
    env.reset(seed=0)
    a = hold_action(env)
    a[index] = value
    with pytest.raises(ValueError, match=match):
        env.step(a)


def test_an_action_of_the_wrong_length_is_rejected(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(7,\).*expected \(8,\)"):
        env.step(np.zeros(7))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"stiffness": (1000, 1000, -5, 60, 60, 60)}, "stiffness"),
        ({"stiffness": (1000, 1000)}, "stiffness"),
        ({"damping_ratio": 0.0}, "damping_ratio"),
        ({"controller_configs": {"type": "BASIC"}}, "controller_configs"),
    ],
)
def test_bad_controller_settings_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_env(**kwargs)
