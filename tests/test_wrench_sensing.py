"""The flange F/T reading: gravity-compensated, TCP frame, control-rate averaged, H_w history."""

import numpy as np
import pytest
from robosuite.models.objects import BoxObject

from robosuite_tasks import ContactRichEnv
from robosuite_tasks.wrench import H_W
from tests.conftest import hold_action, make_env, run


def test_at_rest_in_free_space_the_wrench_is_below_half_a_newton():
    env = make_env()  # default sensor noise on
    env.reset(seed=3)
    obs = run(env, hold_action(env, 0.08), 48)
    hist = obs["wrench_hist"]
    assert np.linalg.norm(hist[:, :3], axis=1).max() < 0.5
    assert np.linalg.norm(hist[:, 3:], axis=1).max() < 0.05


def test_a_known_external_push_is_read_back_within_5_percent(env):
    env.reset(seed=0)
    a = hold_action(env)
    run(env, a, 12)
    d = env.sim.data
    push = np.array([8.0, -5.0, 12.0])  # N, world frame, at the gripper's centre of mass
    d.xfrc_applied[env.gripper_body_id, :3] = push
    try:
        obs = run(env, a, 48)
    finally:
        d.xfrc_applied[env.gripper_body_id, :3] = 0.0
    rot = d.site_xmat[env.tcp_site_id].reshape(3, 3)
    lever = d.xipos[env.gripper_body_id] - d.site_xpos[env.tcp_site_id]
    expected = np.concatenate((rot.T @ push, rot.T @ np.cross(lever, push)))
    f, tau = obs["wrench"][:3], obs["wrench"][3:]
    assert np.linalg.norm(f - expected[:3]) <= 0.05 * np.linalg.norm(expected[:3])
    assert np.linalg.norm(tau - expected[3:]) <= 0.05 * np.linalg.norm(expected[3:])


def test_pressing_the_tool_onto_the_table_reads_negative_fz(env):
    """Paper convention: the tool pressed onto a surface reads F_z = -F_n in the TCP frame."""
    env.reset(seed=0)
    pos, quat = env.tcp_pose()
    for z in np.linspace(pos[2], 0.79, 60):
        obs = run(env, np.concatenate(([pos[0], pos[1], z], quat, [0.0])), 1)
    obs = run(env, np.concatenate(([pos[0], pos[1], 0.79], quat, [0.0])), 24)
    fz = obs["wrench"][2]
    assert fz < -5.0
    assert abs(obs["wrench"][0]) < 0.2 * abs(fz) and abs(obs["wrench"][1]) < 0.2 * abs(fz)


def test_wrench_history_holds_the_last_36_samples_oldest_first(env):
    env.reset(seed=0)
    a = hold_action(env)
    samples = []
    for k in range(H_W + 10):
        if k == H_W:
            env.sim.data.xfrc_applied[env.gripper_body_id, 2] = 10.0  # a push starts
        obs, *_ = env.step(a)
        samples.append(obs["wrench"].copy())
    env.sim.data.xfrc_applied[env.gripper_body_id, 2] = 0.0
    hist = obs["wrench_hist"]
    assert hist.shape == (H_W, 6)
    np.testing.assert_allclose(hist, np.array(samples[-H_W:]))
    np.testing.assert_allclose(hist[-1], obs["wrench"])


def test_each_sample_is_the_average_over_the_control_periods_substeps(env):
    env.reset(seed=0)
    a = hold_action(env)
    d = env.sim.data
    d.xfrc_applied[env.gripper_body_id, 0] = 6.0  # a transient: the readings change within the period
    readings = []
    # The task hook runs after each physics substep, where the sensor takes its reading.
    env._physics_substep = lambda: readings.append(env.wrench_sensor.instantaneous())
    try:
        obs, *_ = env.step(a)
    finally:
        del env._physics_substep
        d.xfrc_applied[env.gripper_body_id, 0] = 0.0
    assert len(readings) == env.n_substeps
    assert np.ptp(np.array(readings)[:, 0]) > 0.1  # the substeps really differed
    np.testing.assert_allclose(obs["wrench"], np.mean(readings, axis=0))


class HeldToolEnv(ContactRichEnv):
    """The base scene with a 108 g block held between the fingers."""

    def _task_objects(self):
        self.tool = BoxObject(name="tool", size=(0.015, 0.015, 0.03), rgba=(0.8, 0.2, 0.2, 1), density=2000)
        return [self.tool]

    def _reset_internal(self):
        super()._reset_internal()
        pos, quat = self.tcp_pose()
        self.sim.data.set_joint_qpos(self.tool.joints[0], np.concatenate((pos, quat[[3, 0, 1, 2]])))
        self.sim.data.qpos[self.finger_qpos_idx] = 0.015  # pads on the block's faces
        self.sim.forward()


@pytest.fixture(scope="module")
def tool_env():
    e = HeldToolEnv(robots="Rizon4s", camera_names=(), wrench_noise_std=(0.0, 0.0))
    yield e
    e.close()


def test_a_held_tools_weight_is_compensated_once_declared_as_payload(tool_env):
    env = tool_env
    env.reset(seed=0)
    mass = env.sim.model.body_mass[env.sim.model.body_name2id(env.tool.root_body)]
    obs = run(env, hold_action(env, 0.0), 48)
    # Undeclared, the block's weight pulls the tool along +z_TCP (TCP z points down).
    assert obs["wrench"][2] == pytest.approx(mass * 9.81, rel=0.05)
    tool_pos = env.sim.data.body_xpos[env.sim.model.body_name2id(env.tool.root_body)]
    com_tcp = env.sim.data.site_xmat[env.tcp_site_id].reshape(3, 3).T @ (tool_pos - env.tcp_pose()[0])
    env.wrench_sensor.set_payload(mass, com_tcp)
    obs = run(env, hold_action(env, 0.0), 24)
    assert np.linalg.norm(obs["wrench"][:3]) < 0.5
    assert np.linalg.norm(obs["wrench"][3:]) < 0.05


def test_a_negative_payload_mass_is_rejected(env):
    with pytest.raises(ValueError, match="payload mass"):
        env.wrench_sensor.set_payload(-0.1)
