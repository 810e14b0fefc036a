"""The one training loop of every method: AdamW, cosine LR with warm-up, an EMA of the weights, resumable,
stage by stage.

    summary = train(policy, train_data, out_dir, config=None, val_data=None, resume=False)

Diffusion Policy's recipe (the paper's Slow planner and all baselines train this way, Sec. IV-C):
AdamW(lr, betas, weight_decay), diffusers' cosine schedule with linear warm-up, and an EMA of the weights
on DP's warm-up schedule; the EMA weights are the deployable policy.

Stages. `policy.training_stages()` lists ordered `TrainStage`s (DP: one, "main"; RDP: the tokenizer,
then latent diffusion with the tokenizer frozen; PhaForce: CAP, then Slow and Fast on CAP's detached
outputs). Each stage has its own optimizer, LR schedule, EMA and step count (config overrides per
stage), trains the submodules it names (default: everything no earlier stage trained) with the
earlier stages' modules frozen at their EMA weights, and computes `policy.stage_loss(stage, batch)`.

out_dir after a run:
    config.json     the training config (written at the start)
    policy.pt       the EMA weights, phaforce_bench.core.policy.save_policy (meta: stage, step, train_samples,
                    samples_seen, wall_time_s, final_loss, val_loss)
    train_state.pt  everything a resumed run needs to continue bit-for-bit: the stage and the completed
                    ones, raw weights, EMA, optimizer, LR scheduler, step, RNG states (torch, CUDA, numpy,
                    python, the shuffle generator)
    log.csv         step, loss, lr, samples_per_s, elapsed_s, val_loss, then the policy's loss terms
                    (log_<stage>.csv per stage for methods with several)

Both checkpoint files are written atomically every checkpoint_every steps and at the end of each stage,
so a killed run leaves the last complete checkpoint; `resume=True` continues from it (finished stages
are skipped) and reaches the same final weights as an uninterrupted run (same device, same data).
"""

import math
import shutil
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from phaforce_bench.lib.io import atomic_write_json
from phaforce_bench.core.policy.base import TrainStage  # noqa: F401  (re-exported by phaforce_bench.core.training)
from phaforce_bench.core.policy.checkpoint import save_policy
from phaforce_bench.core.training.batches import batch_size as _batch_size
from phaforce_bench.core.training.batches import check_finite, to_device, validation_loss
from phaforce_bench.core.training.csvlog import CsvLog, Window
from phaforce_bench.core.training.ema import EMA
from phaforce_bench.core.training.rng import rng_state, seed_everything, set_rng_state, uses_cuda
from phaforce_bench.core.training.schedule import ShuffleSampler, make_lr_schedule
from phaforce_bench.core.training.state import config_dict, load_weights, read_train_state, write_train_state

POLICY_FILE, STATE_FILE, LOG_FILE, CONFIG_FILE = "policy.pt", "train_state.pt", "log.csv", "config.json"


def kept_policy_file(step, stage=None):
    """policy_step<N>.pt (policy_<stage>_step<N>.pt for methods with several stages)."""
    return f"policy_{stage}_step{step}.pt" if stage else f"policy_step{step}.pt"
ROWS_PER_CHECKPOINT = 10  # log.csv gets a row every checkpoint_every / 10 steps (and at every checkpoint)
LOSS_SMOOTHING = 0.95  # progress bar: exponential smoothing of the per-step loss


def stage_config(config, stage):
    """`config` with the stage's overrides applied (the stage's own copy; `config` itself where it has none)."""
    if not stage.overrides:
        return config
    return type(config).from_dict({**config.to_dict(), **stage.overrides})


def _check_stages(policy, stages):
    names = [s.name for s in stages]
    if not stages or len(set(names)) != len(names):
        raise ValueError(f"{policy.name}: training stages {names}: expected one or more, with distinct names")
    modules = dict(policy.named_modules())
    for stage in stages:
        unknown = [m for m in stage.trainable if m not in modules]
        if unknown:
            raise ValueError(f"{policy.name}: stage {stage.name!r} trains unknown submodule(s) {unknown}")


def _owned(name, prefixes):
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def select_parameters(policy, stages, index, base_trainable):
    """Set requires_grad for stage `index`: its own parameters train, everything else is frozen."""
    stage = stages[index]
    earlier = [m for s in stages[:index] for m in (s.trainable or ("",))]
    for name, p in policy.named_parameters():
        if stage.trainable:
            mine = _owned(name, stage.trainable)
        else:
            mine = not ("" in earlier or _owned(name, earlier))
        p.requires_grad_(name in base_trainable and mine)
    return [p for p in policy.parameters() if p.requires_grad]


def train(policy, train_data, out_dir, config=None, val_data=None, resume=False, progress=True, device="cpu",
          log=print, meta=None):
    """Train `policy` on `train_data`, stage by stage; returns a summary dict.

    policy: a phaforce_bench.core.policy.Policy; `policy.stage_loss(stage, batch)` -> (loss (), logs {name: float}).
    train_data / val_data: torch Datasets of dicts of tensors (nested one level, e.g. batch["obs"]["proprio"]).
    config: a PolicyConfig (default policy.config): batch_size, lr, weight_decay, betas, warmup_steps,
        train_steps, ema_power, ema_max_decay, checkpoint_every, seed.
    resume: continue from out_dir/train_state.pt; without it an out_dir holding one is refused.
    meta: extra entries for policy.pt's meta (e.g. the profile and the training task, for records).
    Returns {"steps", "final_loss" (mean training loss of the last log row), "wall_time_s" and
    "samples_per_s" (over all sessions of the run), "out_dir", "stages": {name: that stage's summary}}
    where steps / final_loss are the last stage's.
    """
    config = config if config is not None else policy.config
    stages = tuple(policy.training_stages())
    _check_stages(policy, stages)
    for stage in stages:
        check_config(stage_config(config, stage), train_data)
    out_dir = Path(out_dir)
    state_path = out_dir / STATE_FILE
    if resume:
        state = read_train_state(state_path, policy, config)
    elif state_path.exists():
        raise ValueError(f"{out_dir} already holds a training run ({STATE_FILE}): pass --resume to continue it, "
                         f"or choose another --out")
    else:
        state = None
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out_dir / CONFIG_FILE, config.to_dict())

    if state is None:
        seed_everything(config.seed)
    policy.to(device).train()
    base_trainable = {name for name, p in policy.named_parameters() if p.requires_grad}
    if not base_trainable:
        raise ValueError(f"{policy.name}: no trainable parameters")
    completed = list(state["completed_stages"]) if state is not None else []
    if state is not None:
        load_weights(policy, state["model"], state_path)
    summaries = {}
    try:
        for index, stage in enumerate(stages):
            if stage.name in completed:
                continue
            resume_state = state if state is not None and state["stage"] == stage.name else None
            if resume_state is None:
                if index > 0:
                    seed_everything(config.seed + index)  # a fresh stage draws the same numbers resumed or not
                policy.begin_stage(stage.name, train_data)
            ema, summaries[stage.name] = _train_stage(
                policy, stages, index, completed, stage_config(config, stage), config, base_trainable,
                train_data, val_data, out_dir, resume_state, progress, device, log, dict(meta or {}))
            completed.append(stage.name)
            if index + 1 < len(stages):
                ema.copy_to(policy)  # later stages build on this stage's deployable (EMA) weights, frozen
    finally:
        for name, p in policy.named_parameters():
            p.requires_grad_(name in base_trainable)
    last = summaries[stages[-1].name] if stages[-1].name in summaries else _finished_summary(state, out_dir)
    return {**last, "stages": summaries}


def _finished_summary(state, out_dir):
    wall = float(state["elapsed_s"])
    return {"steps": int(state["step"]), "final_loss": state["final_loss"], "wall_time_s": wall,
            "samples_per_s": state["samples_seen"] / wall if wall > 0 else float("nan"), "out_dir": str(out_dir)}


class _StageRun:
    """One stage's training: its optimiser, schedule, shuffle, EMA and log, and where it stands (the step, the samples
    seen, the losses), which a checkpoint saves whole and a resume restores before the first step."""

    def __init__(self, policy, stages, index, completed, config, base_config, base_trainable, train_data, val_data,
                 out_dir, device, log, extra_meta):
        self.policy, self.stage, self.index, self.multi = policy, stages[index], index, len(stages) > 1
        self.config, self.base_config = config, base_config  # the stage's, and the run's (train_state.pt keeps it)
        self.completed, self.train_data, self.out_dir = completed, train_data, out_dir
        self.device, self.log, self.extra_meta = device, log, extra_meta
        self.params = select_parameters(policy, stages, index, base_trainable)
        if not self.params:
            raise ValueError(f"{policy.name}: stage {self.stage.name!r} has no trainable parameters")
        self._make_optimisation(val_data)
        self.step, self.samples_seen, self.elapsed_before = 0, 0, 0.0
        self.last_loss, self.last_val, self.batches_in_epoch, self.smoothed = float("nan"), None, 0, None
        self.ema = EMA(policy, power=config.ema_power, max_decay=config.ema_max_decay)
        self.total = config.train_steps
        what = f" [{self.stage.name}, stage {index + 1}/{len(stages)}]" if self.multi else ""
        self.what = f"train {policy.name}" + what

    def _make_optimisation(self, val_data):
        """AdamW over the stage's parameters, its LR schedule, the seeded shuffle and the data loaders."""
        config, batch_size = self.config, self.config.batch_size
        self.optimizer = torch.optim.AdamW(self.params, lr=config.lr, betas=tuple(config.betas),
                                           weight_decay=config.weight_decay)
        self.scheduler = make_lr_schedule(self.optimizer, config)
        self.sampler = ShuffleSampler(len(self.train_data), config.seed + self.index)
        # The DataLoader's own generator only seeds workers (none here); passing one keeps it off the global RNG.
        self.loader = DataLoader(self.train_data, batch_size=batch_size, sampler=self.sampler,
                                 drop_last=len(self.train_data) > batch_size, num_workers=0,
                                 generator=torch.Generator(), pin_memory=uses_cuda(self.device))
        self.val_loader = None
        if val_data is not None and len(val_data):
            self.val_loader = DataLoader(val_data, batch_size=batch_size, shuffle=False, num_workers=0,
                                         generator=torch.Generator())

    def restore(self, state):
        """Continue from train_state.pt's `state` of this stage: the EMA, optimiser, schedule, shuffle position,
        progress and RNG states as the checkpoint left them."""
        self.ema.load_state_dict(state["ema"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.scheduler.load_state_dict(state["scheduler"])
        self.sampler.load_state_dict(state["sampler"])
        self.step, self.samples_seen = int(state["step"]), int(state["samples_seen"])
        self.elapsed_before = float(state["elapsed_s"])
        self.last_loss, self.last_val, self.smoothed = state["final_loss"], state["val_loss"], state["smoothed_loss"]
        self.batches_in_epoch = state["sampler"]["consumed"] // self.config.batch_size
        set_rng_state(state["rng"], self.device)

    def open_log(self, resumed):
        """The stage's CSV log (a resumed one continues after its step) and the run's opening line."""
        log_file = f"log_{self.stage.name}.csv" if self.multi else LOG_FILE  # stages log different loss terms
        self.csv_log = CsvLog(self.out_dir / log_file, resume_step=self.step if resumed else None)
        n_params = sum(p.numel() for p in self.params)
        self.log(f"{self.what}: {n_params:,} parameters, {len(self.train_data)} training samples, batch "
                 f"{self.config.batch_size}, steps {self.step} -> {self.total} on {self.device}; "
                 f"writing {self.out_dir}")

    def checkpoint(self, elapsed):
        """policy.pt (the EMA weights) and train_state.pt (everything a resume needs), each written atomically."""
        stage = self.stage.name
        meta = {**self.extra_meta, "stage": stage,
                "stages_completed": self.completed + ([stage] if self.step >= self.total else []),
                "step": self.step, "train_samples": len(self.train_data), "samples_seen": self.samples_seen,
                "wall_time_s": elapsed, "final_loss": self.last_loss, "val_loss": self.last_val}
        save_policy(self.ema.model, self.out_dir / POLICY_FILE, meta)
        write_train_state(self.out_dir / STATE_FILE, {
            "method": self.policy.name, "config": config_dict(self.base_config), "stage": stage,
            "completed_stages": list(self.completed), "step": self.step, "samples_seen": self.samples_seen,
            "elapsed_s": elapsed, "final_loss": self.last_loss, "val_loss": self.last_val,
            "smoothed_loss": self.smoothed, "model": self.policy.state_dict(), "ema": self.ema.state_dict(),
            "optimizer": self.optimizer.state_dict(), "scheduler": self.scheduler.state_dict(),
            "sampler": self.sampler.state_dict(self.batches_in_epoch * self.config.batch_size),
            "rng": rng_state(self.device),
        })

    def optimise(self, batch):
        """One optimiser step on `batch` (the EMA follows); (the loss, the policy's loss terms, the batch's size)."""
        check_finite(batch, self.step + 1)
        n = _batch_size(batch)
        loss, logs = self.policy.stage_loss(self.stage.name, to_device(batch, self.device))
        loss_value = float(loss.detach())
        if not math.isfinite(loss_value):
            raise ValueError(f"loss is {loss_value} at step {self.step + 1}: refusing to take the optimiser step "
                             f"(learning rate too high, or a bad batch?)")
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.scheduler.step()
        self.ema.update(self.policy)
        self.step, self.samples_seen = self.step + 1, self.samples_seen + n
        self.smoothed = (loss_value if self.smoothed is None
                         else LOSS_SMOOTHING * self.smoothed + (1 - LOSS_SMOOTHING) * loss_value)
        return loss_value, logs, n

    def record(self, window, lr, elapsed, is_checkpoint):
        """The log row of the steps in `window` (with the validation loss at a checkpoint); a fresh window."""
        row = window.row(self.step, lr, elapsed)
        self.last_loss = row["loss"]
        if is_checkpoint and self.val_loader is not None:
            self.last_val = row["val_loss"] = validation_loss(self.ema.model, self.val_loader, self.device,
                                                              self.step, self.stage.name)
        self.csv_log.write(row)
        return Window()

    def run(self, progress):
        """Train to the stage's step count: log every checkpoint_every / ROWS_PER_CHECKPOINT steps, checkpoint every
        checkpoint_every steps, at the end and at each kept step (a learning-curve point, policy_step<N>.pt)."""
        from tqdm import tqdm

        config, total = self.config, self.total
        log_every = max(1, config.checkpoint_every // ROWS_PER_CHECKPOINT)
        self.started = time.perf_counter()
        window = Window()
        bar = tqdm(total=total, initial=min(self.step, total), desc=self.what, unit="step", dynamic_ncols=True,
                   disable=not progress)
        batches = iter(self.loader)
        try:
            while self.step < total:
                try:
                    batch = next(batches)
                except StopIteration:  # the epoch is over (or, after a resume, its rest was empty)
                    batches, self.batches_in_epoch = iter(self.loader), 0
                    continue
                self.batches_in_epoch += 1
                lr = self.optimizer.param_groups[0]["lr"]
                loss_value, logs, n = self.optimise(batch)
                window.add(loss_value, logs or {}, n)
                elapsed = self.elapsed()
                bar.update(1)
                bar.set_postfix(loss=f"{self.smoothed:.4g}",
                                samples_per_s=f"{(self.samples_seen / max(elapsed, 1e-9)):.0f}", refresh=False)
                keep = self.step in config.keep_checkpoints
                is_checkpoint = self.step % config.checkpoint_every == 0 or self.step == total or keep
                if self.step % log_every == 0 or is_checkpoint:
                    window = self.record(window, lr, elapsed, is_checkpoint)
                if is_checkpoint:
                    self.checkpoint(self.elapsed())
                if keep:  # a learning-curve point: this step's EMA policy, kept beside the latest
                    kept = kept_policy_file(self.step, self.stage.name if self.multi else None)
                    shutil.copyfile(self.out_dir / POLICY_FILE, self.out_dir / kept)
        except KeyboardInterrupt:
            self.log(f"{self.what}: interrupted at step {self.step}; resume continues from the last checkpoint")
            raise
        finally:
            bar.close()

    def elapsed(self):
        """Seconds the stage has trained, over all its sessions."""
        return self.elapsed_before + time.perf_counter() - self.started

    def summary(self, state):
        """The stage's summary (its wall time over all sessions), logged; a stage resumed finished reports itself."""
        wall = self.elapsed()
        if state is not None and int(state["step"]) >= self.total:
            wall = self.elapsed_before  # nothing left to do: report the finished stage
        summary = {"steps": self.step, "final_loss": self.last_loss, "wall_time_s": wall,
                   "samples_per_s": self.samples_seen / wall if wall > 0 else float("nan"),
                   "out_dir": str(self.out_dir)}
        val = f", val loss {self.last_val:.4g}" if self.last_val is not None else ""
        self.log(f"{self.what}: {self.step} steps in {wall:.1f} s ({summary['samples_per_s']:.0f} samples/s), "
                 f"final loss {self.last_loss:.4g}{val}; EMA policy in {self.out_dir / POLICY_FILE}")
        return summary


def _train_stage(policy, stages, index, completed, config, base_config, base_trainable, train_data, val_data,
                 out_dir, state, progress, device, log, extra_meta):
    """Train stage `index` (from `state`, its train_state.pt, when resumed); (its EMA, its summary)."""
    run = _StageRun(policy, stages, index, completed, config, base_config, base_trainable, train_data, val_data,
                    out_dir, device, log, extra_meta)
    if state is not None:
        run.restore(state)
    run.open_log(resumed=state is not None)
    run.run(progress)
    return run.ema, run.summary(state)


def check_config(config, train_data):
    for name in ("batch_size", "train_steps", "checkpoint_every"):
        if getattr(config, name) < 1:
            raise ValueError(f"{name} = {getattr(config, name)}: expected at least 1")
    if config.warmup_steps < 0:
        raise ValueError(f"warmup_steps = {config.warmup_steps}: expected 0 or more")
    if len(train_data) == 0:
        raise ValueError("the training dataset is empty")
