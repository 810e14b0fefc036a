"""Shapes and structural claims of the shared network components."""

import torch

from phaforce_bench.core.nn.force import ForceEncoder
from phaforce_bench.core.nn.unet1d import ConditionalUnet1D
from phaforce_bench.core.nn.vision import MultiViewEncoder, StateEncoder, crop


def test_force_encoder_returns_per_step_tokens_and_a_pooled_embedding():
    enc = ForceEncoder(d_token=1536, d_pooled=256)
    tokens, pooled = enc(torch.randn(2, 36, 6))
    assert tokens.shape == (2, 36, 1536) and pooled.shape == (2, 256)
    assert enc.receptive_field >= 36  # the newest token sees the whole H_w window


def test_force_tokens_never_see_their_own_future():
    enc = ForceEncoder(d_token=32, d_pooled=8).eval()
    w = torch.randn(1, 36, 6)
    w2 = w.clone()
    w2[:, 20:] += 5.0  # change only samples from step 20 on
    t1, _ = enc(w)
    t2, _ = enc(w2)
    assert torch.allclose(t1[:, :20], t2[:, :20])
    assert not torch.allclose(t1[:, 20:], t2[:, 20:])


def test_three_views_give_the_paper_visual_token_size():
    enc = MultiViewEncoder(("wrist", "left", "right"), width=8).eval()
    images = {v: torch.randint(0, 255, (2, 84, 84, 3), dtype=torch.uint8) for v in enc.views}
    assert enc.out_dim == 3 * 64 and enc(images).shape == (2, 3 * 64)
    assert MultiViewEncoder(("wrist", "left", "right")).out_dim == 1536  # d = 3 x 512


def test_train_crops_randomly_and_eval_crops_the_centre():
    x = torch.arange(84 * 84, dtype=torch.float32).reshape(1, 1, 84, 84)
    assert crop(x, 0.9, train=False).shape == (1, 1, 76, 76)
    assert torch.equal(crop(x, 0.9, train=False), x[:, :, 4:80, 4:80])
    torch.manual_seed(0)
    assert len({crop(x, 0.9, train=True)[0, 0, 0, 0].item() for _ in range(20)}) > 1


def test_state_encoder_gives_a_token_of_the_same_size():
    assert StateEncoder(9, 1536)(torch.randn(4, 9)).shape == (4, 1536)


def test_unet_predicts_noise_of_the_action_chunk_shape():
    net = ConditionalUnet1D(action_dim=10, global_cond_dim=64, down_dims=(32, 64, 128))
    out = net(torch.randn(3, 16, 10), torch.tensor([7]), torch.randn(3, 64))
    assert out.shape == (3, 16, 10)


def test_the_split_film_equals_diffusion_policys_linear_over_the_concatenated_condition():
    """Precomputing the observation half of FiLM is exact algebra, not an approximation."""
    from torch.nn import functional as F

    torch.manual_seed(0)
    net = ConditionalUnet1D(action_dim=10, global_cond_dim=64, down_dims=(32, 64, 128))
    step, obs = torch.randn(3, 128), torch.randn(3, 64)
    for block, (scale, bias) in zip(net.blocks(), zip(*[iter(net.films(step, obs))] * 2)):
        film = block.film(torch.cat((step, obs), dim=-1))  # DP's Linear(Mish(cat(step, obs)))
        ref_scale, ref_bias = film.unsqueeze(-1).chunk(2, dim=1)
        torch.testing.assert_close(scale, ref_scale)
        torch.testing.assert_close(bias, ref_bias)
    assert len(list(net.blocks())) * 2 == len(net.films(step, obs))


def test_the_batch_one_matmul_convolution_equals_torchs():
    from torch.nn import functional as F

    from phaforce_bench.core.nn.unet1d import Conv1d

    torch.manual_seed(0)
    for c_in, c_out, kernel, length in ((10, 48, 5, 16), (192, 96, 5, 4), (48, 10, 1, 16)):
        conv = Conv1d(c_in, c_out, kernel, padding=kernel // 2)
        x = torch.randn(1, c_in, length)
        with torch.no_grad():
            out = conv(x)  # the im2col path
        torch.testing.assert_close(out, F.conv1d(x, conv.weight, conv.bias, padding=kernel // 2), atol=1e-5, rtol=1e-5)


def test_traced_ddim_sampling_follows_the_diffusers_scheduler_loop():
    import copy

    from phaforce_bench.core.nn.diffusion import DiffusionHead

    torch.manual_seed(0)
    head = DiffusionHead(10, 16, 32, down_dims=(32, 64, 128)).eval()
    cond = torch.randn(1, 32)
    eager = head.sample(cond, generator=torch.Generator().manual_seed(3))  # diffusers' step()
    traced = head.optimize_for_inference().sample(cond, generator=torch.Generator().manual_seed(3))
    torch.testing.assert_close(traced, eager, atol=1e-5, rtol=1e-5)
    assert eager.abs().max() <= 1.0 + 1e-6  # clip_sample keeps the chunk in the normalised range
    clone = copy.deepcopy(head)  # copies drop the trace and rebuild it
    torch.testing.assert_close(clone.sample(cond, generator=torch.Generator().manual_seed(3)), traced)


def test_traced_force_encoder_equals_the_eager_one():
    enc = ForceEncoder(d_token=32, d_pooled=8, hidden=16).eval()
    w = torch.randn(2, 36, 6)
    with torch.no_grad():
        eager = enc(w)
        fast = enc.optimize_for_inference()(w)
    for a, b in zip(fast, eager):
        torch.testing.assert_close(a, b)
    assert enc(w)[0].requires_grad  # with gradients on, the eager network runs


def test_minmax_normalizer_maps_the_data_range_to_minus_one_one_and_back():
    import numpy as np
    import pytest

    from phaforce_bench.core.nn.normalizer import Normalizer

    rng = np.random.default_rng(0)
    actions = rng.uniform([-1, 0, 5], [3, 0, 9], size=(500, 3))  # the middle dimension never varies
    norm = Normalizer({"action": ("minmax", 3), "wrench": ("robust", 3)})
    norm.fit({"action": actions, "wrench": rng.standard_t(2, size=(500, 3))})
    y = norm.normalize("action", torch.as_tensor(actions, dtype=torch.float32))
    assert y.min() >= -1 - 1e-5 and y.max() <= 1 + 1e-5 and torch.isfinite(y).all()
    assert torch.allclose(norm.unnormalize("action", y), torch.as_tensor(actions, dtype=torch.float32), atol=1e-5)
    copy = Normalizer({"action": ("minmax", 3), "wrench": ("robust", 3)})
    copy.load_state_dict(norm.state_dict())  # travels inside the policy's state_dict
    assert torch.equal(copy["action"].scale, norm["action"].scale)
    with pytest.raises(ValueError, match="NaN"):
        norm.fit({"action": np.full((3, 3), np.nan)})


def test_robust_scaling_keeps_free_space_readings_distinguishable_despite_contact_spikes():
    import numpy as np

    from phaforce_bench.core.nn.normalizer import FieldNormalizer

    free = np.random.default_rng(1).normal(0, 0.05, size=(900, 1))
    spikes = np.full((100, 1), 80.0)
    robust = FieldNormalizer(1, "robust").fit(np.vstack((free, spikes)))
    minmax = FieldNormalizer(1, "minmax").fit(np.vstack((free, spikes)))
    light = torch.tensor([[2.0]])  # a light contact
    assert robust.normalize(light).abs().item() > 5 * minmax.normalize(light).sub(minmax.normalize(torch.zeros(1, 1))).abs().item()


def test_the_diffusion_head_uses_the_papers_ddim_settings_and_samples_chunks():
    from phaforce_bench.core.nn.diffusion import DiffusionHead

    head = DiffusionHead(action_dim=10, horizon=16, cond_dim=8, down_dims=(16, 32, 64))
    cfg = head.scheduler.config
    assert cfg.num_train_timesteps == 100 and head.inference_steps == 10
    assert cfg.prediction_type == "epsilon" and cfg.beta_schedule == "squaredcos_cap_v2"
    cond = torch.randn(2, 8)
    assert head.loss(torch.randn(2, 16, 10), cond).ndim == 0
    g1, g2 = torch.Generator().manual_seed(0), torch.Generator().manual_seed(0)
    a, b = head.sample(cond, generator=g1), head.sample(cond, generator=g2)
    assert a.shape == (2, 16, 10) and torch.equal(a, b)  # same seed, same chunk


def test_a_frozen_module_called_at_two_batch_sizes_keeps_one_copy_each():
    """PhaForce's CAP runs on the planner's two frames and the corrector's one, alternately: one re-trace per
    call grew an evaluation to 11 GiB."""
    from phaforce_bench.core.nn.force import ForceEncoder

    enc = ForceEncoder(d_token=8, d_pooled=8, hidden=8).eval().optimize_for_inference()
    with torch.no_grad():
        for _ in range(3):
            for b in (1, 2):
                enc(torch.randn(b, 36, 6))
        built = dict(enc._frozen._cache)
        assert len(built) == 2
        for b in (1, 2):
            x = torch.randn(b, 36, 6)
            assert torch.allclose(enc(x)[1], enc.encode(x)[1], atol=1e-5)
        assert all(enc._frozen._cache[k] is v for k, v in built.items())  # no re-trace
        enc.to_pooled.weight.add_(1.0)  # a weight change makes every copy stale
        x = torch.randn(1, 36, 6)
        assert torch.allclose(enc(x)[1], enc.encode(x)[1], atol=1e-5) and len(enc._frozen._cache) == 1
