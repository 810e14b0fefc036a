"""Shared fixtures: environments are built once per module (robosuite.make costs ~0.5 s)."""

import numpy as np
import pytest
import robosuite

import robosuite_tasks  # noqa: F401  (registers the robot, gripper and envs)


def make_env(env_name="ContactRichEnv", **kwargs):
    kwargs.setdefault("robots", "Rizon4s")
    kwargs.setdefault("camera_names", ())
    return robosuite.make(env_name, **kwargs)


def hold_action(env, width=0.0):
    """The 8-D action that holds the current TCP pose."""
    pos, quat = env.tcp_pose()
    return np.concatenate((pos, quat, [width]))


def run(env, action, steps):
    obs = None
    for _ in range(steps):
        obs, _, _, _ = env.step(action)
    return obs


@pytest.fixture(scope="module")
def env():
    e = make_env(wrench_noise_std=(0.0, 0.0))
    yield e
    e.close()
