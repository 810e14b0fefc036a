"""RDP's claims (Xue et al. 2025, as adapted here): the tokenizer compresses chunks it has not seen, its decoder is
causal in force, the latent normaliser maps the encoded data into [-1, 1], and at run time step i of a chunk is
decoded from the wrench measured since the chunk was planned."""

import numpy as np
import pytest
import torch

from baselines.rdp.tokenizer import AsymmetricTokenizer
from phaforce_bench.core.data import SequenceDataset, split_demos
from phaforce_bench.lib.geometry import quat_normalize
from phaforce_bench.core.policy import apply_profile, load_policy, save_policy
from phaforce_bench.core.policy.base import Chunk
from phaforce_bench.core.registry import method_class
from phaforce_bench.app.train import train_method
from tests.test_data import labelled, write_dataset

# Normalised L1 reconstruction of held-out chunks after the test's short training, as a fraction of the error of
# the best constant per chunk (its own mean: what a latent that only kept the chunk's offset would give).
HELD_OUT_FRACTION = 0.5


def smooth_demo(rng, n=60):
    """A demo whose actions move smoothly (what demonstrations look like) and whose wrench rises in contact."""
    t = np.linspace(0, 1, n)[:, None]
    pos = 0.1 * np.sin(2 * np.pi * (t * rng.uniform(0.3, 1.0, 3) + rng.uniform(0, 1, 3)))
    angle = 0.4 * np.sin(2 * np.pi * (t[:, 0] * rng.uniform(0.3, 1.0) + rng.uniform()))
    quat = quat_normalize(np.stack([np.cos(angle / 2), np.sin(angle / 2), np.zeros(n), np.zeros(n)], 1))
    width = np.where(t[:, 0] > rng.uniform(0.3, 0.7), 0.0, 0.08)[:, None]
    wrench = np.zeros((n, 6))
    wrench[:, 2] = -10 * np.clip(np.sin(2 * np.pi * t[:, 0] * rng.uniform(0.5, 1.5)), 0, None)
    return labelled(n, **{"actions": np.concatenate([pos, quat, width], 1), "obs/wrench": wrench + rng.normal(0, 0.3, (n, 6)),
                          "obs/tcp_pose": np.concatenate([pos, quat], 1)})


@pytest.fixture(scope="module")
def smooth_files(tmp_path_factory):
    rng = np.random.default_rng(0)
    folder = tmp_path_factory.mktemp("rdp")
    return (write_dataset(folder / "train.hdf5", [smooth_demo(rng) for _ in range(40)]),
            write_dataset(folder / "held_out.hdf5", [smooth_demo(rng) for _ in range(2)]))


@pytest.fixture(scope="module")
def trained(smooth_files, tmp_path_factory):
    run = tmp_path_factory.mktemp("rdp_run")
    policy, summary = train_method("rdp", smooth_files[0], run, profile="smoke", progress=False, log=lambda *a: None,
                                   overrides={"tokenizer_train_steps": 2000, "batch_size": 32, "lr": 3e-3})
    return run, policy.eval(), summary


def test_rdp_trains_the_tokenizer_then_the_latent_planner_in_one_run(trained):
    run, policy, summary = trained
    assert list(summary["stages"]) == ["tokenizer", "latent"]
    _, meta = load_policy(run / "policy.pt")
    assert meta["stages_completed"] == ["tokenizer", "latent"]


def test_the_tokenizer_reconstructs_held_out_chunks(trained, smooth_files):
    _, policy, _ = trained
    held_out = SequenceDataset(smooth_files[1], fields=("wrench_future",))
    batch = torch.utils.data.default_collate([held_out[i] for i in range(len(held_out))])
    with torch.no_grad():
        target = policy.normalizer.normalize("action", batch["action"])
        latent = policy.encode_chunk(batch["action"])
        decoded = policy.tokenizer.decode(latent, policy.normalizer.normalize("wrench", batch["wrench_future"]))
    error = float((decoded - target).abs().mean())
    constant = float((target - target.mean(1, keepdim=True)).abs().mean())
    assert error < HELD_OUT_FRACTION * constant, (error, constant)
    assert latent.shape[1:] == (policy.config.latent_steps, policy.config.latent_dim)
    assert latent[0].numel() < target[0].numel()  # a compression, not a copy


def test_the_decoder_is_causal_in_the_wrench():
    torch.manual_seed(0)
    tok = AsymmetricTokenizer(10, 16, latent_dim=8).eval()
    latent, wrench = torch.randn(3, 4, 8), torch.randn(3, 16, 6)
    base = tok.decode(latent, wrench)
    for k in (0, 5, 15):
        changed = wrench.clone()
        changed[:, k] += 10.0
        out = tok.decode(latent, changed)
        assert torch.equal(out[:, :k], base[:, :k]), k  # steps before k never see the change
        assert (out[:, k] - base[:, k]).abs().max() > 1e-4, k  # and step k does


def test_the_latent_normaliser_maps_the_encoded_training_data_into_minus_one_one(trained, smooth_files):
    _, policy, _ = trained
    train_demos, _ = split_demos(smooth_files[0], val_fraction=0.1, seed=policy.config.seed)  # what train_method fits on
    data = SequenceDataset(smooth_files[0], demos=train_demos, fields=("wrench_future",))
    actions = torch.stack([data[i]["action"] for i in range(len(data))])
    with torch.no_grad():
        z = policy.latent_normalizer.normalize("latent", policy.encode_chunk(actions))
    assert z.min() >= -1 - 1e-5 and z.max() <= 1 + 1e-5
    assert z.min() < -0.99 and z.max() > 0.99  # fitted on exactly these latents, not a loose bound


def frame(rng, n=1):
    return {"wrench_hist": rng.normal(0, 5, size=(n, 36, 6)).astype(np.float32),
            "proprio": rng.normal(size=(n, 9)).astype(np.float32),
            "object_state": rng.normal(size=(n, 3)).astype(np.float32)}


def test_step_i_of_a_chunk_is_decoded_from_the_wrench_measured_since_it_was_planned(trained):
    _, policy, _ = trained
    rng = np.random.default_rng(3)
    chunk = policy.plan(frame(rng, 2), generator=torch.Generator().manual_seed(0))
    assert isinstance(chunk, Chunk) and chunk.actions.shape == (16, 8)
    assert chunk.payload.shape == (1, policy.config.latent_steps, policy.config.latent_dim)
    obs = frame(rng)
    for i in (0, 3, 15):
        out = policy.correct(obs, chunk.actions[i], i, chunk)
        wrench = torch.as_tensor(obs["wrench_hist"][:, -(i + 1):])
        expected = policy.decode_chunk(chunk.payload, wrench)[0, -1].detach()
        assert np.allclose(out.action[:3], expected[:3].numpy(), atol=1e-6)
        older = {**obs, "wrench_hist": obs["wrench_hist"].copy()}
        older["wrench_hist"][:, :-(i + 1)] += 50.0  # before the chunk was planned: not the decoder's input
        assert np.array_equal(policy.correct(older, chunk.actions[i], i, chunk).action, out.action)
        newer = {**obs, "wrench_hist": obs["wrench_hist"].copy()}
        newer["wrench_hist"][:, -1] += 50.0  # the wrench of now changes the step of now
        assert not np.allclose(policy.correct(newer, chunk.actions[i], i, chunk).action, out.action)
    assert policy.correct(obs, chunk.actions[0], -1, None).action is None  # before the first chunk: hold


def test_a_saved_rdp_plans_and_decodes_as_before(trained, tmp_path):
    run, _, _ = trained
    policy, meta = load_policy(run / "policy.pt")
    save_policy(policy, tmp_path / "again.pt", meta)
    loaded, _ = load_policy(tmp_path / "again.pt")
    for name, value in policy.state_dict().items():
        assert torch.equal(value, loaded.state_dict()[name]), name
    rng = np.random.default_rng(4)
    obs = frame(rng, 2)
    a = policy.plan(obs, generator=torch.Generator().manual_seed(1))
    b = loaded.plan(obs, generator=torch.Generator().manual_seed(1))
    assert np.array_equal(a.actions, b.actions) and torch.equal(a.payload, b.payload)
    one = {k: v[-1:] for k, v in obs.items()}
    assert np.array_equal(policy.correct(one, a.actions[5], 5, a).action, loaded.correct(one, b.actions[5], 5, b).action)


def test_rdp_config_refuses_what_its_design_does_not_have():
    cls = method_class("rdp")
    with pytest.raises(ValueError, match="horizon"):
        cls.config_class(horizon=18)
    with pytest.raises(ValueError, match="use_force"):
        cls.config_class(use_force=True)
    config = apply_profile(cls.config_class(), "cpu")
    assert (config.horizon, config.latent_steps, config.kl_weight) == (16, 4, 1e-6)
