"""Shared fixtures: environments are built once per module (robosuite.make costs ~0.5 s).

The example packages of examples/ (the tiny task "table-press", the method "linear") are found as if pip-installed
(install_examples_in_place), before robosuite_tasks registers every task's Gymnasium id.
"""

import atexit
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import robosuite

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser, as pip vendors it
    from pip._vendor import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def install_examples_in_place():
    """Each example package (examples/<name>/pyproject.toml) importable from its folder, and its entry points read
    from a generated `*.dist-info` (what pip would write), both on sys.path: the registry finds the example task and
    method by name, in this process and in spawned workers (which inherit sys.path), with nothing installed.
    tests/test_outside_packages.py installs them with pip instead. Returns the folder holding the dist-infos."""
    site = Path(tempfile.mkdtemp(prefix="phaforce_examples_"))
    atexit.register(shutil.rmtree, site, ignore_errors=True)
    for pyproject in sorted(EXAMPLES.glob("*/pyproject.toml")):
        project = tomllib.loads(pyproject.read_text())["project"]
        info = site / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(
            f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
        (info / "entry_points.txt").write_text("".join(
            f"[{group}]\n" + "".join(f"{name} = {value}\n" for name, value in points.items()) + "\n"
            for group, points in project.get("entry-points", {}).items()))
        sys.path.insert(0, str(pyproject.parent))
    sys.path.insert(0, str(site))
    return site


EXAMPLES_SITE = install_examples_in_place()

import robosuite_tasks  # noqa: E402,F401  (registers the robot, gripper and envs)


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
