"""The Rizon 4s model matches the published figures (shared/reference/rizon4s.md)."""

import mujoco
import numpy as np
import pytest
from robosuite.models.grippers import GRIPPER_MAPPING
from robosuite.robots import ROBOT_CLASS_MAPPING

from robosuite_tasks.assets import asset_path
from robosuite_tasks.rizon4s import RIZON4S_HOME_QPOS, TCP_OFFSET

# joint: (hard limit low, high, torque limit N*m); link masses in kg.
PUBLISHED_JOINTS = {
    "joint1": (-2.8798, 2.8798, 123), "joint2": (-2.3562, 2.3562, 123),
    "joint3": (-3.0543, 3.0543, 64), "joint4": (-1.9548, 2.7751, 64),
    "joint5": (-3.0543, 3.0543, 39), "joint6": (-1.4835, 4.6251, 39),
    "joint7": (-3.0543, 3.0543, 39),
}
PUBLISHED_MASSES = {"link1": 3.596, "link2": 2.69, "link3": 2.354, "link4": 2.354,
                    "link5": 2.31, "link6": 2.223, "link7": 1.403}


@pytest.fixture(scope="module")
def arm():
    model = mujoco.MjModel.from_xml_path(asset_path("robots", "rizon4s", "robot.xml"))
    return model, mujoco.MjData(model)


def test_rizon4s_and_gravgripper_are_registered_with_robosuite():
    assert "Rizon4s" in ROBOT_CLASS_MAPPING
    assert "GravGripper" in GRIPPER_MAPPING


def test_home_pose_puts_the_flange_at_the_published_point_pointing_down(arm):
    model, data = arm
    data.qpos[:] = RIZON4S_HOME_QPOS
    mujoco.mj_forward(model, data)
    flange = model.body("right_hand").id
    np.testing.assert_allclose(data.xpos[flange], [0.687, -0.113, 0.284], atol=2e-3)
    z_axis = data.xmat[flange].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(z_axis, [0, 0, -1], atol=1e-4)


def test_joint_limits_and_torque_limits_are_the_published_ones(arm):
    model, _ = arm
    for name, (lo, hi, torque) in PUBLISHED_JOINTS.items():
        np.testing.assert_allclose(model.jnt_range[model.joint(name).id], [lo, hi], atol=1e-4)
        act = model.actuator(f"torq_j{name[-1]}")
        np.testing.assert_allclose(act.ctrlrange, [-torque, torque])


def test_link_masses_are_the_published_ones(arm):
    model, _ = arm
    for name, mass in PUBLISHED_MASSES.items():
        assert model.body_mass[model.body(name).id] == pytest.approx(mass)


def test_gripper_weighs_1186_g_and_its_tcp_is_015_m_past_the_flange(env):
    m, d = env.sim.model._model, env.sim.data._data
    assert m.body_subtreemass[env.gripper_body_id] == pytest.approx(1.186, rel=1e-3)
    flange = env.sim.model.body_name2id("robot0_right_hand")
    offset = d.xmat[flange].reshape(3, 3).T @ (d.site_xpos[env.tcp_site_id] - d.xpos[flange])
    np.testing.assert_allclose(offset, [0, 0, TCP_OFFSET], atol=1e-6)


def test_physics_timestep_divides_the_control_period_exactly(env):
    assert env.sim.model.opt.timestep == pytest.approx(1 / 480)
    assert env.control_freq == 24
    assert env.n_substeps == 20
