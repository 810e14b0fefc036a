"""The learning pipeline end to end on a trivially easy task: demos -> dataset -> training -> executor.

A smoke-size DP trained for 1500 steps on 40 expert demonstrations of tests/reach_task.py must reach
the goal (measured: final distances 2.5-7.3 mm against a 15 mm tolerance); the same network untrained
must not. Collect, train_method and evaluate are the code paths of `phaforce-bench collect / train /
eval`. ~90 s.
"""

import pytest

from baselines.dp.modeling_dp import DiffusionPolicy
from phaforce_bench.app.collect import collect
from phaforce_bench.app.evaluate import evaluate
from phaforce_bench.core.policy import load_policy
from phaforce_bench.app.train import train_method
from tests import reach_task

TRIALS = 8
EVAL_SEED = 500  # collection uses seeds 0-39

pytestmark = pytest.mark.long  # ~2.5 min on 2 cores: CI runs it in its second step


def quiet(*args, **kwargs):
    pass


def test_a_smoke_size_dp_trained_on_an_easy_reach_task_reaches_the_goal(tmp_path):
    data = tmp_path / "reach.hdf5"
    collect(reach_task.SPEC.name, 40, data, seed=0, log=quiet, progress=False)
    trained, _ = train_method("dp", data, tmp_path / "run", profile="smoke", progress=False, log=quiet,
                              overrides={"train_steps": 1500, "batch_size": 32, "checkpoint_every": 1500})
    policy, _ = load_policy(tmp_path / "run" / "policy.pt")
    result = evaluate(policy, reach_task.SPEC, trials=TRIALS, seed=EVAL_SEED, log=quiet)
    assert result["success_rate"] >= 0.75, result

    # The control: the same network with its normaliser fitted but no training does not reach it.
    untrained = DiffusionPolicy(trained.config, trained.shapes)
    untrained.load_state_dict({k: v for k, v in trained.state_dict().items() if k.startswith("normalizer.")},
                              strict=False)
    control = evaluate(untrained.eval(), reach_task.SPEC, trials=TRIALS, seed=EVAL_SEED, log=quiet)
    assert control["success_rate"] <= 0.25, control
