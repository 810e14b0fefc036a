"""PhaForce's claims (paper Sec. III): ORI is orthogonal, the gates close with p^c = 0, forbidden channels get no
correction, the routing and the teacher mix are the paper's formulas, the ablations are what they say, and
the staged training freezes CAP before Slow and Fast learn on its outputs."""

import numpy as np
import pytest
import torch

from phaforce_bench.methods.phaforce.corrector import RESIDUAL_SCALE, fast_loss, mixed_teacher, route
from phaforce_bench.methods.phaforce.fusion import DualGatedFusion, orthogonal_residual
from phaforce_bench.core.policy import apply_profile, load_policy
from phaforce_bench.core.registry import get_task, method_class
from phaforce_bench.lib.spec import ALPHA_RPY, ALPHA_XYZ, CHANNELS
from phaforce_bench.app.train import train_method
from tests.test_data import labelled, recorded, write_dataset  # noqa: F401  (recorded: a fixture)

TASKS = ("charger", "usb", "drawer", "wipe-id")
VARIANTS = ("phaforce", "phaforce_wo_pb", "phaforce_wo_ori", "phaforce_wo_fast")


def smoke_policy(method="phaforce", task="table-press", state_dim=3):
    cls = method_class(method)
    config = apply_profile(cls.config_class(), "smoke")
    shapes = {"wrench_hist": (config.wrench_window, 6), "proprio": (9,), "object_state": (state_dim,)}
    return cls(config, shapes, get_task(task)).eval()


def frame(rng, n=1, state_dim=3):
    return {"wrench_hist": rng.normal(size=(n, 36, 6)).astype(np.float32),
            "proprio": rng.normal(size=(n, 9)).astype(np.float32),
            "object_state": rng.normal(size=(n, state_dim)).astype(np.float32)}


def force_cap(policy, contact_logit, phase):
    """Replace CAP's output by a fixed contact logit and a (near) one-hot phase k."""
    k = policy.task.num_phases

    def fixed(visual, wrench, proprio):
        b = wrench.shape[0]
        logits = torch.full((b, k), -30.0)
        logits[:, phase] = 30.0
        return torch.full((b,), float(contact_logit)), logits

    policy.cap.forward = fixed


# --------------------------------------------------------------------------- Slow: dual-gated fusion and ORI
def test_the_orthogonal_residual_is_orthogonal_to_the_visual_token():
    g = torch.Generator().manual_seed(0)
    v, delta = torch.randn(64, 128, generator=g) * 5, torch.randn(64, 128, generator=g)
    perp = orthogonal_residual(delta, v)
    cos = (perp * v).sum(-1) / (perp.norm(dim=-1) * v.norm(dim=-1))
    assert cos.abs().max() < 1e-5
    # and the fused token differs from v_t only orthogonally to it
    fusion = DualGatedFusion(128, 8, 4)
    belief, tokens = torch.softmax(torch.randn(64, 4, generator=g), -1), torch.randn(64, 36, 128, generator=g)
    step = fusion(v, tokens, belief, torch.ones(64, 1)) - v
    assert ((step * v).sum(-1) / (step.norm(dim=-1) * v.norm(dim=-1))).abs().max() < 1e-5
    assert step.norm(dim=-1).min() > 0


def test_with_no_contact_the_fused_token_is_the_visual_token():
    g = torch.Generator().manual_seed(1)
    fusion = DualGatedFusion(64, 8, 5)
    v, tokens = torch.randn(8, 64, generator=g), torch.randn(8, 36, 64, generator=g)
    out = fusion(v, tokens, torch.full((8, 5), 0.2), torch.zeros(8, 1))
    assert torch.equal(out, v)


def test_the_head_gate_is_in_0_1_and_a_closed_head_contributes_nothing():
    g = torch.Generator().manual_seed(2)
    fusion = DualGatedFusion(64, 8, 5)
    belief = torch.softmax(torch.randn(16, 5, generator=g), -1)
    gates = fusion.head_gates(belief)
    assert gates.shape == (16, 8) and gates.min() >= 0 and gates.max() <= 1
    v, tokens = torch.randn(1, 64, generator=g), torch.randn(1, 36, 64, generator=g)
    with torch.no_grad():  # all gates shut: Delta_t is W_O's bias alone, whatever the force tokens
        fusion.head_gate[-1].bias.fill_(-1e4)
        a = fusion.cross_attention(v, tokens, belief[:1])
        b = fusion.cross_attention(v, torch.randn(1, 36, 64, generator=g), belief[:1])
    assert torch.allclose(a, fusion.w_o.bias[None]) and torch.allclose(a, b)


def test_alpha_is_clipped_to_its_bounded_range():
    fusion = DualGatedFusion(16, 4, 2)
    v, tokens, belief = torch.randn(2, 16), torch.randn(2, 36, 16), torch.full((2, 2), 0.5)
    with torch.no_grad():
        fusion.alpha.fill_(50.0)
        big = fusion(v, tokens, belief, torch.ones(2, 1))
        fusion.alpha.fill_(2.0)
        assert torch.allclose(big, fusion(v, tokens, belief, torch.ones(2, 1)))


def test_without_ori_the_condition_is_the_cross_attention_output():
    policy = smoke_policy("phaforce_wo_ori")
    g = torch.Generator().manual_seed(3)
    v, tokens, belief = torch.randn(4, 32, generator=g), torch.randn(4, 36, 32, generator=g), torch.full((4, 3), 1 / 3)
    out = policy.fusion(v, tokens, belief, torch.ones(4, 1))
    assert torch.equal(out, policy.fusion.cross_attention(v, tokens, belief))


# --------------------------------------------------------------------------- Fast: routing and teachers
@pytest.mark.parametrize("task", TASKS)
def test_forbidden_channels_of_each_phase_receive_no_correction_for_any_residual(task):
    spec = get_task(task)
    masks = torch.as_tensor(spec.subspace_masks(), dtype=torch.float32)
    c = torch.randn(256, 6) * RESIDUAL_SCALE * 100
    for k, phase in enumerate(spec.phases):
        belief = torch.zeros(256, spec.num_phases)
        belief[:, k] = 1.0
        delta_xi = route(c, belief, torch.rand(256), masks)
        forbidden = [i for i, ch in enumerate(CHANNELS) if ch not in phase.subspace]
        assert torch.all(delta_xi[:, forbidden] == 0), (task, phase.name)


def test_search_never_moves_z_roll_or_pitch():
    spec = get_task("usb")
    assert set(spec.phases[spec.phase_index("search")].subspace) == {"x", "y", "yaw"}


@pytest.mark.parametrize("task", TASKS)
def test_with_a_one_hot_phase_belief_the_routed_residual_is_B_k_c(task):
    spec = get_task(task)
    masks = torch.as_tensor(spec.subspace_masks(), dtype=torch.float32)
    c = torch.randn(5, 6)
    for k in range(spec.num_phases):
        belief = torch.as_tensor(spec.one_hot(k), dtype=torch.float32).expand(5, -1)
        routed = route(c, belief, torch.ones(5), masks)
        assert torch.equal(routed, c @ torch.diag(masks[k]))
        assert np.allclose(routed[0].numpy(), spec.route(c[0].numpy(), spec.one_hot(k), 1.0), atol=1e-7)


def test_with_no_contact_the_fast_residual_is_zero():
    spec = get_task("usb")
    masks = torch.as_tensor(spec.subspace_masks(), dtype=torch.float32)
    belief = torch.softmax(torch.randn(9, spec.num_phases), -1)
    assert torch.all(route(torch.randn(9, 6) * 10, belief, torch.zeros(9), masks) == 0)
    policy = smoke_policy()
    force_cap(policy, contact_logit=-1e4, phase=1)  # p^c = sigmoid(-1e4) = 0, in the press phase
    out = policy.correct(frame(np.random.default_rng(0)), np.array([0.5, 0, 0.3, 0, 0, 0, 1, 0.05]), 0, None)
    assert out.contact_prob == 0.0 and np.all(out.delta_xi == 0)


def test_the_teacher_mix_is_the_papers_formula_on_hand_computed_wrenches():
    wipe, usb = get_task("wipe-id"), get_task("usb")
    # Wiping, pressing with F_n = 20 N (F_z = -20 N) against F_z* = -12 N: alpha_z (F_z - F_z*) = -4e-4 m (lift).
    wrench = np.array([1.0, -2.0, -20.0, 0.1, 0.2, 0.3])
    belief, p_c = np.array([0.0, 0.2, 0.8, 0.0]), 0.5
    expected = np.zeros(6)
    expected[2] = p_c * 0.8 * ALPHA_XYZ * (-20.0 + 12.0)
    assert np.allclose(wipe.mixed_teacher(wrench, belief, p_c), expected, rtol=0, atol=1e-12)
    # USB search: comply along x y yaw: [alpha F_x, alpha F_y, 0, 0, 0, alpha_yaw tau_z].
    k = usb.phase_index("search")
    search = usb.teacher_targets(wrench)[k]
    assert np.allclose(search, [ALPHA_XYZ * 1.0, ALPHA_XYZ * -2.0, 0, 0, 0, ALPHA_RPY * 0.3], rtol=0, atol=1e-12)
    # the training loss's torch mix is the same formula as the declaration's
    for spec in (wipe, usb):
        beliefs = np.random.default_rng(0).dirichlet(np.ones(spec.num_phases), size=3)
        targets = torch.as_tensor(np.stack([spec.teacher_targets(wrench)] * 3), dtype=torch.float32)
        mixed = mixed_teacher(targets, torch.as_tensor(beliefs, dtype=torch.float32), torch.tensor([0.1, 0.5, 1.0]))
        for i, p in enumerate((0.1, 0.5, 1.0)):
            assert np.allclose(mixed[i].numpy(), spec.mixed_teacher(wrench, beliefs[i], p), rtol=1e-5, atol=1e-9)


def test_the_fast_loss_is_the_l1_distance_in_residual_units():
    target = torch.zeros(2, 6)
    pred = torch.zeros(2, 6)
    pred[0, 2] = RESIDUAL_SCALE[2]  # one unit in z on one of two samples
    assert float(fast_loss(pred, target)) == pytest.approx(0.5)


def test_fast_sees_no_images_and_no_object_state():
    policy = smoke_policy()
    force_cap(policy, contact_logit=5.0, phase=1)
    rng = np.random.default_rng(4)
    obs = frame(rng)
    slow = np.array([0.5, 0, 0.3, 0, 0, 0, 1, 0.05])
    a = policy.correct(obs, slow, 0, None)
    policy.reset()
    b = policy.correct({**obs, "object_state": obs["object_state"] + 10.0}, slow, 0, None)
    assert np.array_equal(a.delta_xi, b.delta_xi)


# --------------------------------------------------------------------------- ablations
def test_the_uniform_belief_ablation_is_uniform_at_test_time_whatever_cap_predicts():
    policy = smoke_policy("phaforce_wo_pb")
    force_cap(policy, contact_logit=5.0, phase=1)
    out = policy.correct(frame(np.random.default_rng(5)), np.array([0.5, 0, 0.3, 0, 0, 0, 1, 0.05]), 0, None)
    assert np.allclose(out.phase_belief, 1 / 3)
    full = smoke_policy("phaforce")
    force_cap(full, contact_logit=5.0, phase=1)
    assert np.allclose(full.correct(frame(np.random.default_rng(5)), np.zeros(8) + [0, 0, 0, 0, 0, 0, 1, 0], 0,
                                    None).phase_belief, [0, 1, 0], atol=1e-6)


def test_without_fast_there_is_no_corrector_network_and_no_residual():
    policy = smoke_policy("phaforce_wo_fast")
    assert policy.fast is None and [s.name for s in policy.training_stages()] == ["cap", "slow"]
    out = policy.correct(frame(np.random.default_rng(6)), np.array([0.5, 0, 0.3, 0, 0, 0, 1, 0.05]), 0, None)
    assert out.delta_xi is None and out.action is None and out.phase_belief is not None


def test_the_variants_differ_only_by_config():
    configs = {m: apply_profile(method_class(m).config_class(), "cpu").to_dict() for m in VARIANTS}
    base = configs["phaforce"]
    diffs = {m: sorted(k for k in base if configs[m][k] != base[k]) for m in VARIANTS}
    assert diffs == {"phaforce": [], "phaforce_wo_pb": ["method", "phase_belief"],
                     "phaforce_wo_ori": ["fusion", "method"], "phaforce_wo_fast": ["method", "use_fast"]}
    # no method code of their own, only rows (w/o Fast declares the run it is derived from, and that without Fast it
    # emits no residual: the executor's version 3 changed nothing for it)
    for m in VARIANTS[1:]:
        assert set(vars(method_class(m))) <= {"__module__", "__doc__", "name", "config_class", "__qualname__",
                                              "derived_from", "residual_corrector", "label", "table_order", "tables"}


# --------------------------------------------------------------------------- CAP labels and staged training
@pytest.fixture(scope="module")
def press_file(tmp_path_factory):
    rng = np.random.default_rng(0)
    n = 40
    contact = np.zeros(n, np.uint8)
    contact[[12, 30]] = 1
    phase = np.repeat([0, 1, 2], [15, 15, 10])
    demos = [labelled(n, **{"labels/contact": contact, "labels/phase": phase,
                            "obs/wrench": rng.normal(size=(n, 6)) * 5}), labelled(30), labelled(25)]
    return write_dataset(tmp_path_factory.mktemp("press") / "press.hdf5", demos)


def test_caps_training_labels_are_the_future_window_K_f_and_the_offset_delta(press_file):
    from phaforce_bench.core.data import SequenceDataset

    cls = method_class("phaforce")
    config = cls.config_class()
    assert (config.contact_future_window, config.phase_offset, config.phase_loss_weight) == (8, 3, 2.0)
    data = SequenceDataset(press_file, demos=["demo_0"], **cls.dataset_options(config))
    contact = np.zeros(40, bool)
    contact[[12, 30]] = True
    phase = np.repeat([0, 1, 2], [15, 15, 10])
    for t in range(40):
        item = data[t]
        assert bool(item["contact_target"]) == contact[t + 1:t + 9].any(), t  # OR over contact_{t+1..t+8}
        assert int(item["phase_target"]) == phase[min(t + 3, 39)], t  # phase_{t+3}
    assert data[4]["contact_target"] == 1 and data[3]["contact_target"] == 0 and data[12]["contact_target"] == 0


def test_caps_height_jitter_shifts_only_caps_frames_by_one_offset_per_sample():
    """cap_height_jitter (beyond the paper): CAP's stage sees each sample's TCP z and declared object heights raised
    by one offset from U(-h, h); every other input sees them as recorded, and the batch (which Slow's and Fast's
    stages read) is left as it was."""
    from dataclasses import replace

    policy = smoke_policy()
    policy.task = replace(policy.task, object_height_dims=(2,))
    policy.config = replace(policy.config, cap_height_jitter=0.03)
    rng = np.random.default_rng(0)
    b, n = 64, policy.config.n_obs_steps
    obs = {k: torch.as_tensor(rng.normal(size=(b, n) + v.shape[1:]).astype(np.float32))
           for k, v in frame(rng).items()}
    before = {k: v.clone() for k, v in obs.items()}
    seen = []
    policy._frames = lambda frames: seen.append(frames) or type(policy)._frames(policy, frames)
    targets = {"contact_target": torch.zeros(b), "phase_target": torch.zeros(b, dtype=torch.long)}
    policy.stage_loss("cap", {"obs": obs, **targets})
    (cap,) = seen
    dz = cap["proprio"][:, 0, 2] - before["proprio"][:, -1, 2]
    assert torch.allclose(cap["object_state"][:, 0, 2] - before["object_state"][:, -1, 2], dz, atol=1e-6)
    assert dz.abs().max() <= 0.03 + 1e-6 and len(set(dz.round(decimals=5).tolist())) > b // 2  # one per sample
    assert torch.equal(cap["proprio"][:, 0, [0, 1, *range(3, 9)]], before["proprio"][:, -1, [0, 1, *range(3, 9)]])
    assert torch.equal(cap["object_state"][:, 0, :2], before["object_state"][:, -1, :2])
    assert torch.equal(cap["wrench_hist"][:, 0], before["wrench_hist"][:, -1])
    assert all(torch.equal(obs[key], before[key]) for key in obs)  # the batch itself is not touched
    with pytest.raises(ValueError, match=r"cap_height_jitter=0.2: expected a height in \[0, 0.1\] m"):
        replace(policy.config, cap_height_jitter=0.2)
    assert "cap_height_jitter" not in apply_profile(method_class("phaforce").config_class(), "cpu").recipe_dict()


def test_the_teacher_targets_of_a_sample_are_the_declarations_on_its_wrench(press_file):
    from phaforce_bench.core.data import SequenceDataset

    cls = method_class("phaforce")
    data = SequenceDataset(press_file, demos=["demo_0"], **cls.dataset_options(cls.config_class()))
    import h5py

    with h5py.File(press_file) as f:
        wrench = f["data/demo_0/obs/wrench"][()]
    spec = get_task("table-press")
    for t in (0, 13, 39):
        assert np.allclose(data[t]["teacher_targets"].numpy(), spec.teacher_targets(wrench[t]), atol=1e-7)


@pytest.fixture(scope="module")
def trained(press_file, tmp_path_factory):
    out = {}
    for method in ("phaforce", "phaforce_wo_fast"):
        run = tmp_path_factory.mktemp(method)
        policy, summary = train_method(method, press_file, run, profile="smoke", progress=False, log=lambda *a: None)
        out[method] = (run, policy, summary)
    return out


def test_cap_is_frozen_while_slow_and_fast_train_on_its_outputs(trained, press_file, tmp_path):
    run, policy, summary = trained["phaforce"]
    assert list(summary["stages"]) == ["cap", "slow", "fast"]
    # CAP as it stood after its own stage (resume the run from a copy of the stage-1 state is not kept, so retrain
    # stage 1 alone and compare): stages are seeded by their index, so CAP's weights are the stage-1 weights.
    cap_only = tmp_path / "cap"
    p2, _ = train_method("phaforce", press_file, cap_only, profile="smoke", progress=False, log=lambda *a: None,
                         overrides={"train_steps": 1})
    final, _ = load_policy(run / "policy.pt")
    for name, value in final.cap.state_dict().items():
        assert torch.equal(value, p2.cap.state_dict()[name]), name


def test_without_fast_cap_and_slow_are_the_full_methods_networks(trained):
    full, _ = load_policy(trained["phaforce"][0] / "policy.pt")
    wo_fast, _ = load_policy(trained["phaforce_wo_fast"][0] / "policy.pt")
    mine = wo_fast.state_dict()
    theirs = {k: v for k, v in full.state_dict().items() if not k.startswith("fast.")}
    assert mine.keys() == theirs.keys()
    for k in mine:
        assert torch.equal(mine[k], theirs[k]), k


def test_a_saved_phaforce_plans_and_corrects_as_before(trained, tmp_path):
    from phaforce_bench.core.policy import save_policy

    run = trained["phaforce"][0]
    policy, meta = load_policy(run / "policy.pt")
    assert meta["stages_completed"] == ["cap", "slow", "fast"]
    save_policy(policy, tmp_path / "again.pt", meta)
    loaded, _ = load_policy(tmp_path / "again.pt")
    rng = np.random.default_rng(7)
    obs, slow = frame(rng, n=2), np.array([0.5, 0, 0.3, 0, 0, 0, 1, 0.05])
    a = policy.plan(obs, generator=torch.Generator().manual_seed(0))
    b = loaded.plan(obs, generator=torch.Generator().manual_seed(0))
    assert np.array_equal(a.actions, b.actions)
    one = {k: v[-1:] for k, v in obs.items()}
    ca, cb = policy.correct(one, slow, 0, None), loaded.correct(one, slow, 0, None)
    assert np.array_equal(ca.delta_xi, cb.delta_xi) and ca.contact_prob == cb.contact_prob
    assert np.abs(ca.delta_xi).max() > 0


def test_the_derived_wo_fast_is_the_trained_wo_fast(trained):
    from phaforce_bench.methods.phaforce.modeling_phaforce import without_fast

    full, _ = load_policy(trained["phaforce"][0] / "policy.pt")
    trained_wo_fast, _ = load_policy(trained["phaforce_wo_fast"][0] / "policy.pt")
    derived = without_fast(full)
    assert derived.name == "phaforce_wo_fast" and derived.config == trained_wo_fast.config
    for k, v in trained_wo_fast.state_dict().items():
        assert torch.equal(v, derived.state_dict()[k]), k


# --------------------------------------------------------------------------- the force figure
def test_the_force_figure_plots_one_episodes_contact_phase_and_force(recorded, tmp_path):
    from phaforce_bench.reporting.plots import episode_traces, plot_episode

    policy, _ = train_method("phaforce", recorded[0], tmp_path / "run", profile="smoke", progress=False,
                             log=lambda *a: None)  # on an expert demo: its chunks stay in the workspace
    policy.eval()
    spec = get_task("table-press")
    traces = episode_traces(policy, spec, seed=3, max_steps=24)
    n = len(traces["t"])
    assert n == 24 and traces["phase_belief"].shape == (n, spec.num_phases) and traces["fz"].shape == (n,)
    assert np.allclose(traces["phase_belief"].sum(1), 1) and ((traces["contact_prob"] >= 0) & (traces["contact_prob"] <= 1)).all()
    plot_episode(traces, spec, tmp_path / "plots" / "fig.png")  # a folder not made yet (a run's first figure)
    assert (tmp_path / "plots" / "fig.png").read_bytes()[:4] == b"\x89PNG"
    assert [f.name for f in (tmp_path / "plots").iterdir()] == ["fig.png"]  # written, then renamed


def test_the_force_figure_of_a_method_without_a_phase_predictor_is_refused():
    from phaforce_bench.reporting.plots import episode_traces

    dp = smoke_policy("dp")
    with pytest.raises(ValueError, match="no contact-aware phase predictor"):
        episode_traces(dp, get_task("table-press"), seed=0, max_steps=2)
