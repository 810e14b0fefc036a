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


def test_every_env_class_has_its_own_docstring():
    from robosuite.environments.base import REGISTERED_ENVS

    from robosuite_tasks import ContactRichEnv

    classes = [c for c in REGISTERED_ENVS.values()
               if issubclass(c, ContactRichEnv) and not c.__module__.startswith("tests")]
    assert ContactRichEnv in classes and len(classes) >= 6  # the base scene and the five tasks at least
    assert [c.__name__ for c in classes if not c.__dict__.get("__doc__")] == []


# ------------------------------------------------------------------ Gymnasium
@pytest.mark.parametrize("gym_id", ["phaforce_bench/ContactRich-v0", "phaforce_bench/Wiping-v0"])
def test_gymnasium_check_env_passes(gym_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(gym_id, camera_size=32)  # the default image mode (three cameras), small frames
    check_env(env.unwrapped)
    env.close()


def test_gymnasium_check_env_passes_in_state_mode_rendering_without_camera_observables():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("phaforce_bench/ContactRich-v0", obs_mode="state")
    check_env(env.unwrapped)
    env.close()
    env = gym.make("phaforce_bench/ContactRich-v0", obs_mode="state", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (84, 84, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()


def test_every_sample_of_the_action_space_is_accepted_by_step():
    env = gym.make("phaforce_bench/ContactRich-v0", obs_mode="state").unwrapped
    space = env.action_space
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    space.seed(0)
    env.reset(seed=0)
    for _ in range(20):
        obs, _, terminated, truncated, _ = env.step(space.sample())
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            env.reset()
    # Every corner of the position box, and the width range's ends in float32, pass the env's own checks.
    box_low, box_high = space.low[:3].astype(np.float64), space.high[:3].astype(np.float64)
    for corner in np.array(np.meshgrid(*zip(box_low, box_high))).T.reshape(-1, 3):
        for width in (space.low[7], space.high[7]):
            env.env.parse_action(np.concatenate((corner, [0.0, 0.0, 0.0, 1.0], [np.float64(width)])))
    env.close()


def test_the_wrapper_scales_a_non_zero_quaternion_to_unit_norm_and_refuses_zero():
    env = gym.make("phaforce_bench/ContactRich-v0", obs_mode="state").unwrapped
    obs, _ = env.reset(seed=0)
    action = np.concatenate((obs["tcp_pose"], [0.05]))
    unit = env.step(action)[0]
    env.reset(seed=0)
    scaled = action.copy()
    scaled[3:7] *= 0.3  # far from unit norm: the env alone refuses it
    with pytest.raises(ValueError, match="unit quaternion"):
        env.env.parse_action(scaled)
    np.testing.assert_allclose(env.step(scaled)[0]["tcp_pose"], unit["tcp_pose"], atol=1e-12)
    scaled[3:7] = 0.0
    with pytest.raises(ValueError, match=r"quaternion .* is zero"):
        env.step(scaled)
    env.close()


def test_gymnasium_reset_takes_numpy_integer_seeds_and_refuses_negative_ones():
    env = gym.make("phaforce_bench/ContactRich-v0", obs_mode="state").unwrapped
    a, _ = env.reset(seed=np.int64(4))
    b, _ = env.reset(seed=4)
    np.testing.assert_array_equal(a["object_state"], b["object_state"])
    with pytest.raises(ValueError, match=r"seed=-1"):
        env.reset(seed=-1)
    env.close()
