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


def _stage_config(config, stage):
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


def _select_parameters(policy, stages, index, base_trainable):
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
        check_config(_stage_config(config, stage), train_data)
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
                policy, stages, index, completed, _stage_config(config, stage), config, base_trainable,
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


def _train_stage(policy, stages, index, completed, config, base_config, base_trainable, train_data, val_data,
                 out_dir, state, progress, device, log, extra_meta):
    from tqdm import tqdm

    stage = stages[index]
    state_path = out_dir / STATE_FILE
    params = _select_parameters(policy, stages, index, base_trainable)
    if not params:
        raise ValueError(f"{policy.name}: stage {stage.name!r} has no trainable parameters")
    optimizer = torch.optim.AdamW(params, lr=config.lr, betas=tuple(config.betas), weight_decay=config.weight_decay)
    scheduler = make_lr_schedule(optimizer, config)
    sampler = ShuffleSampler(len(train_data), config.seed + index)
    batch_size = config.batch_size
    # The DataLoader's own generator only seeds workers (none here); passing one keeps it off the global RNG.
    loader = DataLoader(train_data, batch_size=batch_size, sampler=sampler, drop_last=len(train_data) > batch_size,
                        num_workers=0, generator=torch.Generator(), pin_memory=uses_cuda(device))
    val_loader = None
    if val_data is not None and len(val_data):
        val_loader = DataLoader(val_data, batch_size=batch_size, shuffle=False, num_workers=0,
                                generator=torch.Generator())

    step, samples_seen, elapsed_before, last_loss, last_val = 0, 0, 0.0, float("nan"), None
    batches_in_epoch, smoothed = 0, None
    ema = EMA(policy, power=config.ema_power, max_decay=config.ema_max_decay)
    if state is not None:
        ema.load_state_dict(state["ema"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        sampler.load_state_dict(state["sampler"])
        step, samples_seen, elapsed_before = int(state["step"]), int(state["samples_seen"]), float(state["elapsed_s"])
        last_loss, last_val, smoothed = state["final_loss"], state["val_loss"], state["smoothed_loss"]
        batches_in_epoch = state["sampler"]["consumed"] // batch_size
        set_rng_state(state["rng"], device)
    multi = len(stages) > 1
    log_file = f"log_{stage.name}.csv" if multi else LOG_FILE  # stages log different loss terms
    csv_log = CsvLog(out_dir / log_file, resume_step=step if state is not None else None)

    total = config.train_steps
    log_every = max(1, config.checkpoint_every // ROWS_PER_CHECKPOINT)
    n_params = sum(p.numel() for p in params)
    what = f"train {policy.name}" + (f" [{stage.name}, stage {index + 1}/{len(stages)}]" if multi else "")
    log(f"{what}: {n_params:,} parameters, {len(train_data)} training samples, batch {batch_size}, "
        f"steps {step} -> {total} on {device}; writing {out_dir}")

    def checkpoint(elapsed):
        meta = {**extra_meta, "stage": stage.name, "stages_completed": completed + ([stage.name] if step >= total else []),
                "step": step, "train_samples": len(train_data), "samples_seen": samples_seen,
                "wall_time_s": elapsed, "final_loss": last_loss, "val_loss": last_val}
        save_policy(ema.model, out_dir / POLICY_FILE, meta)
        write_train_state(state_path, {
            "method": policy.name, "config": config_dict(base_config), "stage": stage.name,
            "completed_stages": list(completed), "step": step, "samples_seen": samples_seen, "elapsed_s": elapsed,
            "final_loss": last_loss, "val_loss": last_val, "smoothed_loss": smoothed,
            "model": policy.state_dict(), "ema": ema.state_dict(), "optimizer": optimizer.state_dict(),
            "scheduler": scheduler.state_dict(), "sampler": sampler.state_dict(batches_in_epoch * batch_size),
            "rng": rng_state(device),
        })

    started = time.perf_counter()
    window = Window()
    bar = tqdm(total=total, initial=min(step, total), desc=what, unit="step", dynamic_ncols=True, disable=not progress)
    batches = iter(loader)
    try:
        while step < total:
            try:
                batch = next(batches)
            except StopIteration:  # the epoch is over (or, after a resume, its rest was empty)
                batches, batches_in_epoch = iter(loader), 0
                continue
            batches_in_epoch += 1
            check_finite(batch, step + 1)
            n = _batch_size(batch)
            loss, logs = policy.stage_loss(stage.name, to_device(batch, device))
            loss_value = float(loss.detach())
            if not math.isfinite(loss_value):
                raise ValueError(f"loss is {loss_value} at step {step + 1}: refusing to take the optimiser step "
                                 f"(learning rate too high, or a bad batch?)")
            lr = optimizer.param_groups[0]["lr"]
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            scheduler.step()
            ema.update(policy)
            step, samples_seen = step + 1, samples_seen + n
            window.add(loss_value, logs or {}, n)
            smoothed = loss_value if smoothed is None else LOSS_SMOOTHING * smoothed + (1 - LOSS_SMOOTHING) * loss_value

            elapsed = elapsed_before + time.perf_counter() - started
            bar.update(1)
            bar.set_postfix(loss=f"{smoothed:.4g}", samples_per_s=f"{(samples_seen / max(elapsed, 1e-9)):.0f}",
                            refresh=False)
            keep = step in config.keep_checkpoints
            is_checkpoint = step % config.checkpoint_every == 0 or step == total or keep
            if step % log_every == 0 or is_checkpoint:
                row = window.row(step, lr, elapsed)
                last_loss = row["loss"]
                if is_checkpoint and val_loader is not None:
                    last_val = row["val_loss"] = validation_loss(ema.model, val_loader, device, step, stage.name)
                csv_log.write(row)
                window = Window()
            if is_checkpoint:
                checkpoint(elapsed_before + time.perf_counter() - started)
            if keep:  # a learning-curve point: this step's EMA policy, kept beside the latest
                shutil.copyfile(out_dir / POLICY_FILE, out_dir / kept_policy_file(step, stage.name if multi else None))
    except KeyboardInterrupt:
        log(f"{what}: interrupted at step {step}; resume continues from the last checkpoint")
        raise
    finally:
        bar.close()

    wall = elapsed_before + time.perf_counter() - started
    if state is not None and int(state["step"]) >= total:
        wall = elapsed_before  # nothing left to do: report the finished stage
    summary = {"steps": step, "final_loss": last_loss, "wall_time_s": wall,
               "samples_per_s": samples_seen / wall if wall > 0 else float("nan"), "out_dir": str(out_dir)}
    val = f", val loss {last_val:.4g}" if last_val is not None else ""
    log(f"{what}: {step} steps in {wall:.1f} s ({summary['samples_per_s']:.0f} samples/s), "
        f"final loss {last_loss:.4g}{val}; EMA policy in {out_dir / POLICY_FILE}")
    return ema, summary


def check_config(config, train_data):
    for name in ("batch_size", "train_steps", "checkpoint_every"):
        if getattr(config, name) < 1:
            raise ValueError(f"{name} = {getattr(config, name)}: expected at least 1")
    if config.warmup_steps < 0:
        raise ValueError(f"warmup_steps = {config.warmup_steps}: expected 0 or more")
    if len(train_data) == 0:
        raise ValueError("the training dataset is empty")
