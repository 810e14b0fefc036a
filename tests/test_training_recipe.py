"""Training recipes beyond the paper's defaults: the world-height augmentation (PolicyConfig.height_jitter: one offset
per sample on every absolute height, nothing else touched, none at 0, configs recorded before the field still one
recipe) and a profile's overrides for one task's trainings (TASK_PROFILES), the same for every method."""

import json
from dataclasses import replace

import pytest
import torch

from phaforce_bench.core.data import SequenceDataset
from phaforce_bench.core.registry import get_task
from tests.test_data import labelled, two_demo_file, write_dataset  # noqa: F401  (fixture)


@pytest.fixture
def heights_task():
    """table-press declaring its object_state's index 2 a world height (its state here is 3 random numbers)."""
    return replace(get_task("table-press"), object_height_dims=(2,))


def test_one_offset_per_sample_raises_the_tcp_the_action_targets_and_the_declared_object_heights(two_demo_file,
                                                                                               heights_task):
    plain = SequenceDataset(two_demo_file, task=heights_task, fields=("action_history",))
    shifted = SequenceDataset(two_demo_file, task=heights_task, fields=("action_history",), height_jitter=0.03)
    torch.manual_seed(0)
    offsets = []
    for i in range(len(plain)):
        a, b = plain[i], shifted[i]
        d = b["obs"]["proprio"][..., 2] - a["obs"]["proprio"][..., 2]
        offset = float(d.flatten()[0])
        assert torch.allclose(d, torch.full_like(d, offset), atol=1e-6)  # every frame by the same offset
        for got, want in ((b["action"][..., 2], a["action"][..., 2]),
                          (b["action_history"][..., 2], a["action_history"][..., 2]),
                          (b["obs"]["object_state"][..., 2], a["obs"]["object_state"][..., 2])):
            assert torch.allclose(got - want, torch.full_like(want, offset), atol=1e-6)
        # x, y, the rotation, the width, the other object dims and the wrench history stay as they were
        assert torch.equal(b["obs"]["proprio"][..., :2], a["obs"]["proprio"][..., :2])
        assert torch.equal(b["obs"]["proprio"][..., 3:], a["obs"]["proprio"][..., 3:])
        assert torch.equal(b["action"][..., 3:], a["action"][..., 3:])
        assert torch.equal(b["obs"]["object_state"][..., :2], a["obs"]["object_state"][..., :2])
        assert torch.equal(b["obs"]["wrench_hist"], a["obs"]["wrench_hist"])
        offsets.append(offset)
    assert max(abs(o) for o in offsets) <= 0.03 + 1e-6 and len(set(round(o, 6) for o in offsets)) == len(offsets)


def test_no_jitter_leaves_the_samples_and_the_random_state_untouched(two_demo_file, heights_task):
    ds = SequenceDataset(two_demo_file, task=heights_task)
    state = torch.get_rng_state()
    ds[3]
    assert torch.equal(torch.get_rng_state(), state)  # trainings recorded before the field draw the same numbers


def test_a_jitter_outside_its_range_or_with_images_is_refused(two_demo_file):
    from baselines.dp.configuration_dp import DPConfig

    with pytest.raises(ValueError, match=r"height_jitter=0.2: expected a height in \[0, 0.1\] m"):
        SequenceDataset(two_demo_file, height_jitter=0.2)
    with pytest.raises(ValueError, match="height_jitter=0.2"):
        DPConfig(obs_mode="state", height_jitter=0.2)
    with pytest.raises(ValueError, match="obs_mode='image' sees the scene in images"):
        DPConfig(obs_mode="image", height_jitter=0.03)


def test_a_config_recorded_before_the_field_is_the_same_recipe_and_a_jittered_one_is_another(tmp_path):
    from phaforce_bench.app.records import config_hash
    from phaforce_bench.app.runner.folder import check_results_folder
    from phaforce_bench.app.runner.plan import plan_jobs, resolve_profile
    from phaforce_bench.app.train import resolved_config

    config = resolved_config("dp", "cpu")
    before = {k: v for k, v in json.loads(json.dumps(config.to_dict())).items() if k != "height_jitter"}
    assert "height_jitter" not in config.recipe_dict()
    assert config_hash(type(config).from_dict(before)) == config_hash(config)  # one leaderboard row, one recipe
    assert config_hash(replace(config, height_jitter=0.04)) != config_hash(config)

    profile = resolve_profile("cpu", tasks=["charger"], methods=["dp"])
    jobs = [j for j in plan_jobs(profile, tmp_path) if j.kind == "train" and "--seed" not in j.argv]
    run = tmp_path / "runs" / "dp_charger"
    run.mkdir(parents=True)
    jobs[0].done.touch()
    (run / "config.json").write_text(json.dumps(before))
    check_results_folder(tmp_path, profile, jobs)  # recorded before the field: accepted, not retrained
    (run / "config.json").write_text(json.dumps({**before, "height_jitter": 0.0}))
    check_results_folder(tmp_path, profile, jobs)
    (run / "config.json").write_text(json.dumps({**before, "height_jitter": 0.04}))
    with pytest.raises(ValueError, match=r"dp_charger/config.json: height_jitter = 0.04, this run's plan has 0.0"):
        check_results_folder(tmp_path, profile, jobs)


def test_a_profiles_overrides_for_one_task_reach_every_methods_training_on_it_and_the_folder_check(monkeypatch,
                                                                                                  tmp_path):
    from phaforce_bench.app.runner.folder import check_results_folder
    from phaforce_bench.app.runner.plan import plan_jobs, resolve_profile
    from phaforce_bench.app.train import resolved_config
    from phaforce_bench.core.policy import base

    monkeypatch.setitem(base.TASK_PROFILES, "cpu", {"wipe-id": {"train_steps": 12000, "height_jitter": 0.03}})
    for method in ("dp", "phaforce"):
        wiping = resolved_config(method, "cpu", task="wipe-id")
        assert (wiping.train_steps, wiping.height_jitter) == (12000, 0.03)
        assert resolved_config(method, "cpu", task="wipe-ood").train_steps == 12000  # trained on Wipe-ID's data
        assert resolved_config(method, "cpu", task="charger").train_steps == 6000  # other tasks: the profile's
    profile = resolve_profile("cpu", tasks=["wipe-id"], methods=["dp"])
    (job,) = [j for j in plan_jobs(profile, tmp_path) if j.kind == "train" and "--seed" not in j.argv]
    job.done.parent.mkdir(parents=True)
    job.done.touch()
    plain = json.loads(json.dumps(resolved_config("dp", "cpu").to_dict()))
    (job.done.parent / "config.json").write_text(json.dumps(plain))
    with pytest.raises(ValueError, match=r"dp_wipe-id/config.json: height_jitter = 0.0, this run's plan has 0.03"):
        check_results_folder(tmp_path, profile, [job])  # trained before the task's recipe: not skipped as done
    (job.done.parent / "config.json").write_text(json.dumps({**plain, "train_steps": 12000, "height_jitter": 0.03}))
    check_results_folder(tmp_path, profile, [job])


def test_the_cpu_profile_trains_wiping_twice_as_long_with_the_grasp_window_for_every_method():
    from phaforce_bench.app.train import resolved_config
    from phaforce_bench.core.registry import method_class, method_names

    for method in method_names():
        wiping, charger = resolved_config(method, "cpu", task="wipe-ood"), resolved_config(method, "cpu", task="charger")
        assert (wiping.train_steps, charger.train_steps) == (12000, 6000), method
        assert 6000 in wiping.keep_checkpoints
        assert (wiping.gripper_obs, charger.gripper_obs) == ("grasp_window", "none"), method
        # nothing else differs: the wiping recipe is the budget and the gripper's bit, and for PhaForce's CAP the
        # height jitter
        phaforce = method_class(method).config_class.__name__.startswith("PhaForce")
        assert {k for k, v in wiping.to_dict().items() if charger.to_dict()[k] != v} == (
            {"train_steps", "keep_checkpoints", "gripper_obs"} | ({"cap_height_jitter"} if phaforce else set())), method
        assert not phaforce or wiping.cap_height_jitter == 0.04
