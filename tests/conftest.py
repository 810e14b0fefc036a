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


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """smoke_run(method, task) -> (run folder with policy.pt, its dataset): 2 expert demonstrations of `task` and a
    smoke-profile training of `method` on them, made once per session (~30 s each on 2 cores). The policies act
    badly; they exist so that what reads a trained run (eval, the diagnostics) can be run end to end."""
    from phaforce_bench.app.collect import collect
    from phaforce_bench.app.train import train_method

    root = tmp_path_factory.mktemp("smoke_runs")
    made = {}

    def make(method, task):
        if (method, task) not in made:
            data = root / f"{task}.hdf5"
            if not data.exists():
                collect(task, 2, data, seed=0, progress=False, log=lambda *a: None)
            run = root / f"{method}_{task}"
            train_method(method, data, run, task=task, profile="smoke", overrides={"train_steps": 20},
                         progress=False, log=lambda *a: None)
            made[method, task] = (run, data)
        return made[method, task]

    return make
