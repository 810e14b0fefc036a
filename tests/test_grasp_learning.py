"""The learning study's fix, held: DP trained with the `cpu` recipe grasps the drawer handle where the expert
does, not in mid-air.

Before the fix (the planner saw its own gripper width), DP closed the gripper 9-16 cm before the handle on the
drawer's own training seeds and never recovered (first close at steps 15-22 against the experts' 86-87).
With the width hidden (PolicyConfig.gripper_obs = "none", every profile) and the `cpu` budget, it closes at
the handle. Smoke and quick budgets are too small to show it: a quick-size DP trained 1500 steps on 8 drawer
demonstrations still dips to a 10-17 mm opening before the handle with the width hidden (BENCHMARKS.md,
"Learning study"), so this check trains the `cpu` recipe itself and is marked slow (~15 min on one core):
`pytest -m slow tests/test_grasp_learning.py`.
"""

import h5py
import numpy as np
import pytest

from phaforce_bench.app.collect import collect
from phaforce_bench.app.diag.closes import demo_close, episode_close
from phaforce_bench.core.executor import run_episode
from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.registry import get_task
from phaforce_bench.app.train import train_method

pytestmark = pytest.mark.slow

DEMOS = 80
TRAINING_SEEDS = (0, 1, 2, 3)  # demonstration seeds (collect uses seeds 0..DEMOS-1)
# m: the first close within this of where the same seed's expert closed. Measured with the recipe
# (phaforce-bench diag trace-gripper --checkpoint runs/dp_drawer/policy.pt --task drawer --data data/drawer.hdf5 --seeds 0-3): 13, 9, 5 and 49 mm
# (seed 3 dips early, then grasps and opens the drawer); before the fix 96-158 mm.
NEAR_THE_EXPERTS_CLOSE = 0.06


def quiet(*args, **kwargs):
    pass


def test_dp_with_the_cpu_recipe_closes_at_the_handle_on_training_seeds(tmp_path):
    data = tmp_path / "drawer.hdf5"
    collect("drawer", DEMOS, data, seed=0, log=quiet, progress=False)
    train_method("dp", data, tmp_path / "run", profile="cpu", progress=False, log=quiet,
                 overrides={"keep_checkpoints": ()})
    spec = get_task("drawer")
    policy, _ = load_policy(tmp_path / "run" / "policy.pt", task=spec)
    env = spec.make_env("state")
    misses = []
    with h5py.File(data, "r") as f:
        for seed in TRAINING_SEEDS:
            assert f[f"data/demo_{seed}"].attrs["seed"] == seed
            expert = demo_close(f, f"demo_{seed}")
            episode, records = run_episode(env, spec, policy, seed=seed, max_steps=expert.step + 60)
            close = episode_close(episode, records)
            distance = np.inf if close is None else float(np.linalg.norm(close.tcp_pos - expert.tcp_pos))
            if distance > NEAR_THE_EXPERTS_CLOSE:
                misses.append((seed, None if close is None else close.step, expert.step, round(distance, 3)))
    env.close()
    # (seed, policy's first close step, expert's, distance in m): at most one seed may miss.
    assert len(misses) <= 1, misses
