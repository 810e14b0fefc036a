"""The base environment through robosuite.make and Gymnasium: seeding, evaluate(), instability."""

import gymnasium as gym
import numpy as np
import pytest
import robosuite

from tests.conftest import hold_action, make_env, run


def rollout(env, seed, steps=12):
    env.reset(seed=seed)
    a = hold_action(env, 0.05)
    a[0] += 0.03
    obs = run(env, a, steps)
    return obs["wrench_hist"].copy(), obs["tcp_pose"].copy()


def test_robosuite_make_builds_the_scene_with_its_observations():
    env = robosuite.make("ContactRichEnv", robots="Rizon4s", camera_names=("wrist", "left", "right"))
    obs = env.reset(seed=0)
    for key, shape in [("wrench", (6,)), ("wrench_hist", (36, 6)), ("tcp_pose", (7,)), ("gripper_width", (1,)),
                       ("wrist_image", (84, 84, 3)), ("left_image", (84, 84, 3)), ("right_image", (84, 84, 3))]:
        assert obs[key].shape == shape, key
    assert env.action_dim == 8
    low, high = env.action_spec
    assert low[7] == 0.0 and high[7] == 0.1


def test_reset_with_a_seed_is_reproducible():
    env = make_env()  # with sensor noise, drawn from the env's seeded generator
    h1, p1 = rollout(env, seed=7)
    rollout(env, seed=8)
    h2, p2 = rollout(env, seed=7)
    np.testing.assert_array_equal(h1, h2)
    np.testing.assert_array_equal(p1, p2)
    h3, _ = rollout(env, seed=8)
    assert not np.array_equal(h1, h3)


def test_every_step_reports_an_evaluate_dict(env):
    env.reset(seed=0)
    _, reward, done, info = env.step(hold_action(env))
    assert info["evaluate"] == {"success": False, "unstable": False}
    assert reward == 0.0 and not done and info["termination_reason"] is None


def test_the_episode_ends_at_the_horizon_and_refuses_further_steps():
    env = make_env(horizon=5)
    env.reset(seed=0)
    a = hold_action(env)
    for _ in range(4):
        assert not env.step(a)[2]
    _, _, done, info = env.step(a)
    assert done and info["termination_reason"] == "horizon"
    with pytest.raises(ValueError, match="terminated episode"):
        env.step(a)


def test_a_simulation_instability_ends_the_episode_with_a_recorded_reason(env, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning log (MUJOCO_LOG.TXT) to the cwd
    env.reset(seed=0)
    a = hold_action(env)
    env.sim.data.qvel[env.arm_qvel_idx[3]] = np.nan
    _, _, done, info = env.step(a)  # no exception from inside MuJoCo
    assert done
    assert info["termination_reason"].startswith("sim_instability")
    assert info["evaluate"]["unstable"]
    env.reset(seed=0)  # and the env is usable again
    assert not env.step(hold_action(env))[2]


def test_only_the_rizon4s_is_accepted():
    with pytest.raises(ValueError, match=r"robots='Panda'.*Rizon4s"):
        make_env(robots="Panda")


def test_gymnasium_make_gives_the_same_env_behind_the_gymnasium_api():
    env = gym.make("phaforce_bench/ContactRich-v0", camera_names=(), horizon=3)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert env.action_space.shape == (8,)
    action = np.concatenate((obs["tcp_pose"], [0.05])).astype(np.float32)
    for _ in range(2):
        obs, reward, terminated, truncated, info = env.step(action)
        assert not terminated and not truncated
    obs, reward, terminated, truncated, info = env.step(action)
    assert truncated and not terminated
    assert obs["wrench_hist"].shape == (36, 6)
    env.close()
