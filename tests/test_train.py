"""The trainer's claims: the loss falls, the EMA and LR follow their schedules, a killed run resumes exactly."""

import csv
import math
import random

import numpy as np
import pytest
import torch
from torch import nn
from torch.nn import functional as F

from phaforce_bench.core.policy import Policy, PolicyConfig, load_policy
from phaforce_bench.core.registry import register_method
from phaforce_bench.core.training import EMA, LOG_COLUMNS, train

torch.set_num_threads(1)
QUIET = {"progress": False, "log": lambda *a: None}
D_IN, D_OUT = 4, 3


class Killed(Exception):
    """Stands in for the run being killed mid-training."""


@register_method
class LinearPolicy(Policy):
    """y = W x + b with an MSE loss; a little input noise from the global torch RNG (as diffusion draws it)."""

    name = "test-train-linear"

    def __init__(self, config, shapes, task=None):
        super().__init__(config, shapes, task)
        self.net = nn.Linear(shapes["x"][0], shapes["y"][0])
        self.register_buffer("seen", torch.zeros(()))  # a buffer: the EMA copies it, never averages it
        self.kill_at_step = None  # raise Killed when training reaches this step (1-based)
        self.train_calls = 0

    def loss(self, batch):
        x = batch["obs"]["x"]
        if self.training:
            self.train_calls += 1
            if self.train_calls == self.kill_at_step:
                raise Killed()
            self.seen += x.shape[0]
            x = x + 0.01 * torch.randn_like(x)
        loss = F.mse_loss(self.net(x), batch["y"])
        return loss, {"mse": loss.detach()}


class LinearData(torch.utils.data.Dataset):
    """A fixed linear map; x is jittered by numpy and python RNGs, so resuming must restore those too."""

    def __init__(self, n=64, seed=0, nan_at=None):
        g = np.random.default_rng(seed)
        self.x = g.normal(size=(n, D_IN)).astype(np.float32)
        w = np.arange(D_IN * D_OUT, dtype=np.float32).reshape(D_OUT, D_IN) / 10
        self.y = self.x @ w.T + 0.5
        self.nan_at = nan_at

    def __len__(self):
        return len(self.x)

    def __getitem__(self, i):
        x = self.x[i] + np.random.normal(scale=0.01, size=D_IN).astype(np.float32) * random.choice((-1.0, 1.0))
        if self.nan_at in (i, "every"):
            x[0] = np.nan
        return {"obs": {"x": torch.from_numpy(x)}, "y": torch.from_numpy(self.y[i])}


def make_config(**overrides):
    base = dict(method=LinearPolicy.name, batch_size=8, lr=3e-2, warmup_steps=4, train_steps=40,
                checkpoint_every=10, seed=0)
    return PolicyConfig(**{**base, **overrides})


def make_policy(config, init_seed=0):
    torch.manual_seed(init_seed)
    return LinearPolicy(config, {"x": (D_IN,), "y": (D_OUT,)})


def read_log(out_dir):
    with open(out_dir / "log.csv", newline="") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def test_the_training_loss_falls(tmp_path):
    config = make_config(train_steps=60, lr=0.1)
    summary = train(make_policy(config), LinearData(), tmp_path, **QUIET)
    _, rows = read_log(tmp_path)
    assert summary["steps"] == 60 and summary["out_dir"] == str(tmp_path)
    assert summary["final_loss"] == pytest.approx(float(rows[-1]["loss"]))
    assert float(rows[-1]["loss"]) < 0.05 * float(rows[0]["loss"])
    assert summary["wall_time_s"] > 0 and summary["samples_per_s"] > 0


def test_ema_follows_diffusion_policys_decay_schedule():
    ema_decays = [EMA(nn.Linear(1, 1)).decay(k) for k in (0, 1, 10, 10**8)]
    assert ema_decays[0] == 0.0  # the first update copies the weights
    assert ema_decays[1] == pytest.approx(1 - 2 ** -0.75)
    assert ema_decays[2] == pytest.approx(1 - 11 ** -0.75)
    assert ema_decays[3] == 0.9999  # capped at ema_max_decay

    model = make_policy(make_config())
    ema = EMA(model, power=0.75, max_decay=0.9999)
    expected = model.net.weight.detach().double().clone()
    for k in range(20):
        with torch.no_grad():
            model.net.weight.normal_()
            model.seen.fill_(k)
        decay = min(0.9999, 1 - (1 + k) ** -0.75)
        expected = decay * expected + (1 - decay) * model.net.weight.detach().double()
        assert ema.update(model) == pytest.approx(decay)
        assert torch.allclose(ema.model.net.weight.double(), expected, atol=1e-6)
        assert ema.model.seen.item() == k  # buffers are copied, not averaged

    restored = EMA(make_policy(make_config(), init_seed=9))
    restored.load_state_dict(ema.state_dict())
    assert restored.updates == 20 and torch.equal(restored.model.net.weight, ema.model.net.weight)
    target = make_policy(make_config(), init_seed=7)
    ema.copy_to(target)
    assert torch.equal(target.net.weight, ema.model.net.weight)


def test_a_killed_and_resumed_run_ends_with_the_same_weights(tmp_path):
    config = make_config(train_steps=40, checkpoint_every=10)
    data, val = LinearData(n=60), LinearData(n=20, seed=1)  # 60 / 8: an epoch ends mid-checkpoint
    train(make_policy(config), data, tmp_path / "straight", val_data=val, **QUIET)

    killed = make_policy(config)
    killed.kill_at_step = 24  # dies 3 steps past the step-20 checkpoint, mid-epoch
    with pytest.raises(Killed):
        train(killed, data, tmp_path / "resumed", val_data=val, **QUIET)
    _, rows = read_log(tmp_path / "resumed")
    assert int(rows[-1]["step"]) == 23  # the killed run logged past its last checkpoint

    # a differently initialised policy: every weight must come from train_state.pt
    summary = train(make_policy(config, init_seed=5), data, tmp_path / "resumed", val_data=val, resume=True,
                    **QUIET)
    assert summary["steps"] == 40
    straight, _ = load_policy(tmp_path / "straight" / "policy.pt")
    resumed, meta = load_policy(tmp_path / "resumed" / "policy.pt")
    for key, value in straight.state_dict().items():
        assert torch.equal(value, resumed.state_dict()[key]), key
    assert meta["step"] == 40

    _, rows_straight = read_log(tmp_path / "straight")
    _, rows_resumed = read_log(tmp_path / "resumed")
    assert [r["step"] for r in rows_resumed] == [r["step"] for r in rows_straight]  # rows 21-23 dropped
    for a, b in zip(rows_straight, rows_resumed):
        assert (a["loss"], a["lr"], a["val_loss"]) == (b["loss"], b["lr"], b["val_loss"])


def test_a_nan_in_a_batch_raises_naming_the_key_and_step(tmp_path):
    config = make_config()
    with pytest.raises(ValueError, match=r"\['obs'\]\['x'\] at step 1\b"):
        train(make_policy(config), LinearData(nan_at="every"), tmp_path / "first", **QUIET)
    with pytest.raises(ValueError, match=r"\['obs'\]\['x'\] at step \d+"):  # one bad sample, wherever it falls
        train(make_policy(config), LinearData(nan_at=0), tmp_path / "one", **QUIET)

    class NaNLoss(LinearPolicy):
        name = "test-train-nan-loss"

        def loss(self, batch):
            loss, logs = super().loss(batch)
            return loss * float("nan"), logs

    torch.manual_seed(0)
    with pytest.raises(ValueError, match="loss is nan at step 1"):
        train(NaNLoss(config, {"x": (D_IN,), "y": (D_OUT,)}), LinearData(), tmp_path / "loss", **QUIET)


def test_an_existing_run_is_never_overwritten_without_resume(tmp_path):
    config = make_config(train_steps=10)
    train(make_policy(config), LinearData(), tmp_path, **QUIET)
    before = (tmp_path / "train_state.pt").read_bytes()
    with pytest.raises(ValueError, match="--resume"):
        train(make_policy(config), LinearData(), tmp_path, **QUIET)
    assert (tmp_path / "train_state.pt").read_bytes() == before

    with pytest.raises(FileNotFoundError, match="no training state"):
        train(make_policy(config), LinearData(), tmp_path / "empty", resume=True, **QUIET)
    (tmp_path / "train_state.pt").write_bytes(before[: len(before) // 2])  # a truncated file
    with pytest.raises(ValueError, match="corrupt"):
        train(make_policy(config), LinearData(), tmp_path, resume=True, **QUIET)


def test_resuming_with_another_optimisation_config_is_refused(tmp_path):
    train(make_policy(make_config(train_steps=10)), LinearData(), tmp_path, **QUIET)
    with pytest.raises(ValueError, match="batch_size"):
        config = make_config(train_steps=20, batch_size=4)
        train(make_policy(config), LinearData(), tmp_path, config=config, resume=True, **QUIET)
    config = make_config(train_steps=20)  # extending the run is allowed
    assert train(make_policy(config), LinearData(), tmp_path, config=config, resume=True, **QUIET)["steps"] == 20


def test_a_run_started_before_a_config_field_was_added_resumes_at_that_fields_default(tmp_path):
    """A field added later (ADDED_LATER, e.g. height_jitter) is missing from an older run's train_state.pt; at its
    default it is the behaviour that run trained with, so the resume goes on (it was refused: "None -> 0.0")."""
    train(make_policy(make_config(train_steps=10)), LinearData(), tmp_path, **QUIET)
    path = tmp_path / "train_state.pt"
    state = torch.load(path, weights_only=True)
    del state["config"]["height_jitter"]  # as a run saved before the field existed
    torch.save(state, path)
    config = make_config(train_steps=20)
    assert train(make_policy(config), LinearData(), tmp_path, config=config, resume=True, **QUIET)["steps"] == 20


def test_log_csv_has_a_row_per_interval_and_val_loss_at_checkpoints(tmp_path):
    config = make_config(train_steps=45, checkpoint_every=20)  # rows every 2 steps, checkpoints 20, 40, 45
    train(make_policy(config), LinearData(), tmp_path, val_data=LinearData(n=20, seed=1), **QUIET)
    columns, rows = read_log(tmp_path)
    assert tuple(columns[: len(LOG_COLUMNS)]) == LOG_COLUMNS and columns[len(LOG_COLUMNS):] == ["mse"]
    assert [int(r["step"]) for r in rows] == list(range(2, 45, 2)) + [45]
    with_val = [int(r["step"]) for r in rows if r["val_loss"]]
    assert with_val == [20, 40, 45]
    elapsed = [float(r["elapsed_s"]) for r in rows]
    assert elapsed == sorted(elapsed) and all(float(r["samples_per_s"]) > 0 for r in rows)
    assert all(math.isfinite(float(r["loss"])) for r in rows)
    assert (tmp_path / "config.json").exists()


def test_policy_pt_loads_and_holds_the_ema_weights(tmp_path):
    config = make_config(train_steps=30)
    policy = make_policy(config)
    train(policy, LinearData(), tmp_path, **QUIET)
    loaded, meta = load_policy(tmp_path / "policy.pt", method=LinearPolicy.name)
    state = torch.load(tmp_path / "train_state.pt", weights_only=True)
    assert torch.equal(loaded.net.weight, state["ema"]["weights"]["net.weight"])
    assert not torch.equal(loaded.net.weight, policy.net.weight)  # EMA, not the raw weights
    assert torch.equal(state["model"]["net.weight"], policy.net.weight)
    assert loaded.seen.item() == policy.seen.item() == 30 * 8  # the buffer travelled unaveraged
    assert meta["step"] == 30 and meta["train_samples"] == 64 and meta["samples_seen"] == 240
    assert math.isfinite(meta["final_loss"]) and meta["wall_time_s"] > 0


def test_the_learning_rate_warms_up_linearly_then_decays_by_cosine(tmp_path):
    config = make_config(train_steps=30, warmup_steps=6, checkpoint_every=5)  # a log row every step
    train(make_policy(config), LinearData(), tmp_path, **QUIET)
    _, rows = read_log(tmp_path)
    lrs = [float(r["lr"]) for r in rows]  # lr of step k+1 = the scheduler's value after k steps
    expected = [config.lr * k / 6 if k < 6 else config.lr * 0.5 * (1 + math.cos(math.pi * (k - 6) / 24))
                for k in range(30)]
    assert lrs == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert lrs[0] == 0.0 and max(lrs) == pytest.approx(config.lr) and lrs.index(max(lrs)) == 6
    assert all(a > b for a, b in zip(lrs[6:], lrs[7:]))


@register_method
class TwoStagePolicy(Policy):
    """An encoder trained first on its own loss, then a head on the frozen encoder's outputs (the shape of
    RDP's tokenizer -> latent diffusion and PhaForce's CAP -> Slow / Fast)."""

    name = "test-train-two-stage"

    def __init__(self, config, shapes, task=None):
        super().__init__(config, shapes, task)
        self.encoder = nn.Linear(D_IN, D_OUT)
        self.head = nn.Linear(D_OUT, D_OUT)
        self.register_buffer("feature_mean", torch.zeros(D_OUT))  # fitted when the head stage begins (RDP's latent normaliser)
        self.kill_at_step, self.calls, self.encoder_at_head_start, self.begun = None, 0, None, []

    def training_stages(self):
        from phaforce_bench.core.policy import TrainStage

        return (TrainStage("encoder", ("encoder",), {"train_steps": 20}),
                TrainStage("head", ("head",), {"train_steps": 30, "lr": 1e-2}))

    @torch.no_grad()
    def begin_stage(self, stage, train_data):
        self.begun.append((stage, {k: v.clone() for k, v in self.encoder.state_dict().items()}))
        if stage == "head":
            x = torch.stack([train_data[i]["obs"]["x"] for i in range(len(train_data))])
            self.feature_mean.copy_(self.encoder(x).mean(0))

    def stage_loss(self, stage, batch):
        x, y = batch["obs"]["x"], batch["y"]
        if self.training:
            self.calls += 1
            if self.calls == self.kill_at_step:
                raise Killed()
            x = x + 0.01 * torch.randn_like(x)
        if stage == "encoder":
            loss = F.mse_loss(self.encoder(x), y)
        else:
            if self.training and self.encoder_at_head_start is None:
                self.encoder_at_head_start = {k: v.clone() for k, v in self.encoder.state_dict().items()}
            loss = F.mse_loss(self.head(self.encoder(x).detach() - self.feature_mean), y)
        return loss, {"mse": loss.detach()}


def make_two_stage(init_seed=0):
    torch.manual_seed(init_seed)
    return TwoStagePolicy(make_config(method=TwoStagePolicy.name), {"x": (D_IN,), "y": (D_OUT,)})


def test_stages_train_in_order_each_with_its_own_steps_and_earlier_modules_frozen(tmp_path):
    policy = make_two_stage()
    summary = train(policy, LinearData(), tmp_path, val_data=LinearData(n=16, seed=1), **QUIET)
    assert summary["stages"]["encoder"]["steps"] == 20 and summary["stages"]["head"]["steps"] == 30
    assert (tmp_path / "log_encoder.csv").exists() and (tmp_path / "log_head.csv").exists()
    final, meta = load_policy(tmp_path / "policy.pt")
    assert meta["stages_completed"] == ["encoder", "head"]
    for key, value in policy.encoder_at_head_start.items():  # the head stage never moved the encoder
        assert torch.equal(final.encoder.state_dict()[key], value), key
    assert all(p.requires_grad for p in policy.parameters())  # freezing is undone after training
    # begin_stage ran once per stage, before its first step; the head's saw the encoder's final (EMA) weights
    assert [stage for stage, _ in policy.begun] == ["encoder", "head"]
    for key, value in policy.begun[1][1].items():
        assert torch.equal(value, final.encoder.state_dict()[key]), key
    assert torch.equal(final.feature_mean, policy.feature_mean) and final.feature_mean.abs().sum() > 0


def test_a_run_killed_in_a_later_stage_resumes_there_and_ends_with_the_same_weights(tmp_path):
    data, val = LinearData(n=60), LinearData(n=20, seed=1)
    train(make_two_stage(), data, tmp_path / "straight", val_data=val, **QUIET)
    for kill_at in (15, 36):  # inside the encoder stage, and inside the head stage past its checkpoint
        killed = make_two_stage()
        killed.kill_at_step = kill_at
        with pytest.raises(Killed):
            train(killed, data, tmp_path / f"resumed{kill_at}", val_data=val, **QUIET)
        again = make_two_stage(init_seed=9)
        train(again, data, tmp_path / f"resumed{kill_at}", val_data=val, resume=True, **QUIET)
        # a stage resumed from one of its checkpoints does not begin again (what begin_stage set is in the saved
        # weights); a stage the killed run never reached begins as usual
        assert [stage for stage, _ in again.begun] == (["head"] if kill_at == 15 else []), kill_at
        straight, _ = load_policy(tmp_path / "straight" / "policy.pt")
        resumed, _ = load_policy(tmp_path / f"resumed{kill_at}" / "policy.pt")
        for key, value in straight.state_dict().items():
            assert torch.equal(value, resumed.state_dict()[key]), (kill_at, key)


def test_a_stage_naming_an_unknown_submodule_is_refused(tmp_path, monkeypatch):
    from phaforce_bench.core.policy import TrainStage

    policy = make_two_stage()
    monkeypatch.setattr(policy, "training_stages", lambda: (TrainStage("a", ("decoder",)),))
    with pytest.raises(ValueError, match=r"stage 'a' trains unknown submodule\(s\) \['decoder'\]"):
        train(policy, LinearData(), tmp_path, **QUIET)


def test_learning_curve_points_keep_their_own_checkpoint_with_a_validation_loss(tmp_path):
    config = make_config(train_steps=40, checkpoint_every=20, keep_checkpoints=(15, 40))
    train(make_policy(config), LinearData(), tmp_path, val_data=LinearData(n=16, seed=1), **QUIET)
    for step in (15, 40):
        _, meta = load_policy(tmp_path / f"policy_step{step}.pt")
        assert meta["step"] == step and meta["val_loss"] is not None
    assert not (tmp_path / "policy_step20.pt").exists()
    _, rows = read_log(tmp_path)
    assert [r["step"] for r in rows if r["val_loss"]] == ["15", "20", "40"]
