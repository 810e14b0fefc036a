"""Diffusion Policy and DP (force-concat): honesty checks of the baselines."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from diffusers.optimization import get_cosine_schedule_with_warmup

from baselines.dp.configuration_dp import DPConfig
from baselines.dp.modeling_dp import DiffusionPolicy
from baselines.dp_force.configuration_dp_force import DPForceConfig
from baselines.dp_force.modeling_dp_force import DiffusionPolicyForceConcat
from phaforce_bench.lib.geometry import action8_to_action10
from phaforce_bench.core.policy import Chunk, apply_profile, load_policy, save_policy

SHAPES = {"object_state": (5,), "wrench_hist": (36, 6), "proprio": (9,)}  # s_t without the width (default)


def tiny_batch(b=4, seed=0):
    g = torch.Generator().manual_seed(seed)
    a8 = np.tile(np.array([0.1, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0, 0.05]), (b, 16, 1))
    a8[..., :3] += torch.randn(b, 16, 3, generator=g).numpy() * 0.02
    return {
        "obs": {"object_state": torch.randn(b, 2, 5, generator=g), "proprio": torch.randn(b, 2, 9, generator=g),
                "wrench_hist": torch.randn(b, 2, 36, 6, generator=g)},
        "action": torch.as_tensor(action8_to_action10(a8), dtype=torch.float32),
    }


def fit_on(policy, batch):
    policy.fit_normalizer({"action": batch["action"].reshape(-1, 10).numpy(),
                           "proprio": batch["obs"]["proprio"].reshape(-1, 9).numpy(),
                           "wrench": batch["obs"]["wrench_hist"].reshape(-1, 6).numpy(),
                           "object_state": batch["obs"]["object_state"].reshape(-1, 5).numpy()})


def make(cls, config_cls, profile="smoke"):
    torch.manual_seed(0)
    policy = cls(apply_profile(config_cls(), profile), SHAPES)
    fit_on(policy, smooth_batch(16))
    return policy


def smooth_batch(b, seed=0):
    """Straight reaches of random direction: the structure of real action chunks."""
    g = np.random.default_rng(seed)
    ramp = np.linspace(0, 1, 16)[None, :, None]
    a8 = np.tile(np.array([0.1, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0, 0.05]), (b, 16, 1))
    a8[..., :3] += g.normal(0, 0.05, (b, 1, 3)) * ramp
    obs = {k: torch.as_tensor(g.normal(size=(b, 2) + SHAPES[k]), dtype=torch.float32) for k in SHAPES}
    return {"obs": obs, "action": torch.as_tensor(action8_to_action10(a8), dtype=torch.float32)}


def overfit(policy, steps, lr=1e-3):
    torch.set_num_threads(1)
    torch.manual_seed(1)
    batch = smooth_batch(2)
    opt = torch.optim.AdamW(policy.parameters(), lr=lr)
    # The trainer's schedule (diffusers' cosine with warm-up): a constant lr leaves the loss noisy at the end.
    schedule = get_cosine_schedule_with_warmup(opt, num_warmup_steps=min(50, steps // 10), num_training_steps=steps)

    def mean_loss(n=64):
        with torch.no_grad():
            return float(np.mean([policy.loss(batch)[0].item() for _ in range(n)]))

    before = mean_loss()
    for _ in range(steps):
        loss, _ = policy.loss(batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
        schedule.step()
    return before, mean_loss()


@pytest.mark.slow
def test_the_loss_falls_tenfold_when_overfitting_one_tiny_batch():
    """~8 min on one core (pytest -m slow): DP's U-Net at (128, 256, 512) memorises two chunks
    (measured 1.096 -> 0.006 with the cosine schedule; 0.106-0.111 with a constant lr, too close to 10x)."""
    torch.manual_seed(0)
    config = replace(apply_profile(DPConfig(), "smoke"), unet_down_dims=(128, 256, 512), d_model=256)
    policy = DiffusionPolicy(config, SHAPES)
    fit_on(policy, smooth_batch(16))
    before, after = overfit(policy, 2500)
    print(f"overfit: loss {before:.3f} -> {after:.3f}")
    assert after < before / 10


@pytest.mark.parametrize("cls, config_cls", [(DiffusionPolicy, DPConfig), (DiffusionPolicyForceConcat, DPForceConfig)])
def test_the_loss_falls_when_fitting_one_tiny_batch(cls, config_cls):
    """The fast check of the default suite (the tenfold one is marked slow)."""
    policy = make(cls, config_cls)
    before, after = overfit(policy, 150)
    assert after < 0.85 * before


def test_dp_force_concat_conditions_on_the_force_embedding_and_dp_does_not():
    dp, dpf = make(DiffusionPolicy, DPConfig), make(DiffusionPolicyForceConcat, DPForceConfig)
    batch = tiny_batch(2)
    other = {**batch["obs"], "wrench_hist": batch["obs"]["wrench_hist"] + 10.0}
    assert torch.equal(dp.encode_obs(batch["obs"]), dp.encode_obs(other))
    assert not torch.allclose(dpf.encode_obs(batch["obs"]), dpf.encode_obs(other))


def obs_seq():
    b = tiny_batch(1)["obs"]
    return {k: v[0].numpy() for k, v in b.items()}


def test_plan_returns_an_absolute_chunk_of_env_actions():
    planned = make(DiffusionPolicy, DPConfig).eval().plan(obs_seq(), generator=torch.Generator().manual_seed(0))
    assert isinstance(planned, Chunk) and planned.payload is None  # DP carries nothing for a corrector
    chunk = planned.actions
    assert chunk.shape == (16, 8)
    np.testing.assert_allclose(np.linalg.norm(chunk[:, 3:7], axis=1), 1.0, atol=1e-6)
    assert np.all((chunk[:, 7] >= 0) & (chunk[:, 7] <= 0.1))


def test_save_then_load_gives_identical_actions_for_the_same_seed(tmp_path):
    policy = make(DiffusionPolicyForceConcat, DPForceConfig).eval().optimize_for_inference()  # as load_policy
    save_policy(policy, tmp_path / "policy.pt", meta={"step": 3})
    loaded, meta = load_policy(tmp_path / "policy.pt")
    assert type(loaded) is DiffusionPolicyForceConcat and meta["step"] == 3
    a = policy.plan(obs_seq(), generator=torch.Generator().manual_seed(5))
    b = loaded.plan(obs_seq(), generator=torch.Generator().manual_seed(5))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("cls,config_cls", [(DiffusionPolicy, DPConfig), (DiffusionPolicyForceConcat, DPForceConfig)])
def test_the_inference_fast_path_plans_the_same_chunk_as_the_eager_network(cls, config_cls):
    policy = make(cls, config_cls).eval()
    eager = policy.plan(obs_seq(), generator=torch.Generator().manual_seed(2))
    fast = policy.optimize_for_inference().plan(obs_seq(), generator=torch.Generator().manual_seed(2))
    np.testing.assert_allclose(fast, eager, atol=1e-5)
    with torch.no_grad():  # a weight update must reach the traced copy
        policy.head.net.final[1].bias.add_(0.5)
    np.testing.assert_allclose(policy.plan(obs_seq(), generator=torch.Generator().manual_seed(2)),
                               policy.optimize_for_inference(False).plan(obs_seq(), generator=torch.Generator().manual_seed(2)),
                               atol=1e-5)


def test_a_checkpoint_of_another_method_or_a_corrupt_file_is_refused(tmp_path):
    path = tmp_path / "policy.pt"
    save_policy(make(DiffusionPolicy, DPConfig), path)
    with pytest.raises(ValueError, match="a 'dp' checkpoint, expected 'dp_force'"):
        load_policy(path, method="dp_force")
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ValueError, match="not a readable phaforce-bench checkpoint"):
        load_policy(path)
    (tmp_path / "x.pt").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="x.pt"):
        load_policy(tmp_path / "x.pt")


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")  # the hostile file's own protocol
def test_a_checkpoint_that_would_run_code_is_not_executed(tmp_path):
    import pickle

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    path = tmp_path / "evil.pt"
    torch.save({"format": "phaforce-bench/policy-v2", "evil": Evil()}, path, pickle_protocol=pickle.DEFAULT_PROTOCOL)
    with pytest.raises(ValueError, match="unsafe"):
        load_policy(path)


def test_the_gripper_head_commands_only_the_tasks_levels_and_adds_its_cross_entropy():
    from dataclasses import replace

    from phaforce_bench.core.registry import get_task

    config = replace(apply_profile(DPConfig(), "smoke"), gripper_head=True)
    with pytest.raises(ValueError, match="gripper levels"):
        DiffusionPolicy(config, SHAPES, get_task("table-press"))  # table-press declares no levels
    task = replace(get_task("table-press"), gripper_levels=(0.08, 0.0))
    torch.manual_seed(0)
    policy = DiffusionPolicy(config, SHAPES, task)
    fit_on(policy, smooth_batch(16))
    _, logs = policy.loss(smooth_batch(8))
    assert logs["gripper_loss"] > 0 and "diffusion_loss" in logs
    widths = np.asarray(policy.eval().plan(obs_seq(), generator=torch.Generator().manual_seed(0)))[:, 7]
    assert set(np.round(widths, 6)) <= {0.08, 0.0}


def test_the_ddim_step_count_is_an_evaluation_choice_that_changes_the_sampling():
    policy = make(DiffusionPolicy, DPConfig).eval().optimize_for_inference()
    ten = policy.plan(obs_seq(), generator=torch.Generator().manual_seed(5)).actions
    assert [h.inference_steps for h in policy.diffusion_heads()] == [10]  # the paper's DDIM 100/10
    policy.set_inference_steps(100)
    hundred = policy.plan(obs_seq(), generator=torch.Generator().manual_seed(5)).actions
    assert [h.inference_steps for h in policy.diffusion_heads()] == [100] and not np.allclose(ten, hundred)
    policy.set_inference_steps(10)  # back: the same chunk as before
    np.testing.assert_array_equal(policy.plan(obs_seq(), generator=torch.Generator().manual_seed(5)).actions, ten)
    for bad in (0, 101, 2.5, True):
        with pytest.raises(ValueError, match="inference steps"):
            policy.set_inference_steps(bad)
