"""Names that moved keep working: a checkpoint saved before PhaForce moved from phaforce_bench.phaforce to
phaforce_bench.methods.phaforce still loads and plans what it planned then, and the 0.1.0 flat module names import
the moved modules (with a DeprecationWarning)."""

import json
from pathlib import Path

import numpy as np
import torch

from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.policy.checkpoint import read_checkpoint

FIXTURE = Path(__file__).parent / "fixtures" / "phaforce_before_layer_packages.pt"


def test_a_checkpoint_saved_before_the_layer_packages_loads_and_plans_the_same_chunk():
    payload = read_checkpoint(FIXTURE)
    assert payload["method"] == "phaforce" and "6e878d6" in payload["meta"]["made_by"]
    policy, _ = load_policy(FIXTURE)
    assert type(policy).__module__ == "phaforce_bench.methods.phaforce.modeling_phaforce"
    rng = np.random.default_rng(0)  # the frames the fixture's reference was planned on
    n = policy.config.n_obs_steps
    obs = {"wrench_hist": rng.normal(size=(n, 36, 6)).astype(np.float32),
           "proprio": rng.normal(size=(n, 9)).astype(np.float32),
           "object_state": rng.normal(size=(n, 5)).astype(np.float32)}
    chunk = policy.plan(obs, generator=torch.Generator().manual_seed(0))
    expected = np.array(json.loads(FIXTURE.with_suffix(".json").read_text())["plan_seed0_actions"])
    np.testing.assert_allclose(np.asarray(chunk.actions), expected, atol=1e-4)  # torch thread counts sum in other orders


def test_the_flat_module_names_of_0_1_0_import_the_moved_modules_themselves_with_a_warning():
    import importlib
    import sys
    import warnings

    from phaforce_bench.lib.moved import MOVED, new_name

    for old in MOVED:
        assert importlib.util.find_spec(new_name(f"phaforce_bench.{old}")) is not None, old
    sys.modules.pop("phaforce_bench.policy.base", None)
    sys.modules.pop("phaforce_bench.policy", None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from phaforce_bench.policy.base import Policy as OldPolicy
    from phaforce_bench.core.policy.base import Policy

    assert OldPolicy is Policy  # one class: an outside subclass of the old name is a Policy to the registry
    assert any("phaforce_bench.core.policy" in str(w.message) for w in caught)
    assert new_name("phaforce_bench.tasks") is None and new_name("phaforce_bench.core.registry") is None
