"""The one training loop of every method: AdamW, cosine LR with warm-up, an EMA of the weights, resumable.

    summary = train(policy, train_data, out_dir, config=None, val_data=None, resume=False)

Diffusion Policy's recipe (the paper's Slow planner and all baselines train this way, Sec. IV-C):
AdamW(lr, betas, weight_decay), diffusers' cosine schedule with linear warm-up, and an EMA of the weights
on DP's warm-up schedule; the EMA weights are the deployable policy.

out_dir after a run:
    config.json     the training config (written at the start)
    policy.pt       the EMA weights, phaforce_bench.policy.save_policy (meta: step, train_samples,
                    samples_seen, wall_time_s, final_loss, val_loss)
    train_state.pt  everything a resumed run needs to continue bit-for-bit: raw weights, EMA, optimizer,
                    LR scheduler, step, RNG states (torch, CUDA, numpy, python, the shuffle generator)
    log.csv         step, loss, lr, samples_per_s, elapsed_s, val_loss, then the policy's own loss terms

Both checkpoint files are written atomically every config.checkpoint_every steps and at the end, so a
killed run leaves the last complete checkpoint; `resume=True` continues from it and reaches the same
final weights as an uninterrupted run (same device, same data).
"""

import copy
import csv
import io
import json
import math
import random
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, Sampler

from phaforce_bench.io import atomic_write_bytes, atomic_write_json, atomic_write_text
from phaforce_bench.policy.checkpoint import save_policy

STATE_FORMAT = "phaforce-bench/train-state-v1"
POLICY_FILE, STATE_FILE, LOG_FILE, CONFIG_FILE = "policy.pt", "train_state.pt", "log.csv", "config.json"
LOG_COLUMNS = ("step", "loss", "lr", "samples_per_s", "elapsed_s", "val_loss")
ROWS_PER_CHECKPOINT = 10  # log.csv gets a row every checkpoint_every / 10 steps (and at every checkpoint)
VAL_BATCHES = 4  # validation loss over at most this many batches: a trend, not an evaluation
VAL_SEED = 12345  # validation draws the same diffusion noise at every checkpoint, so its values compare
LOSS_SMOOTHING = 0.95  # progress bar: exponential smoothing of the per-step loss
# A resumed run may extend or re-space the run; any other change would silently break reproducibility.
RESUMABLE_CHANGES = ("train_steps", "checkpoint_every")


# ---------------------------------------------------------------- EMA
class EMA:
    """Exponential moving average of a model's weights on Diffusion Policy's warm-up schedule.

    The k-th update (k = 0, 1, ...) uses decay_k = min(max_decay, 1 - (1 + k) ** -power): the first update
    copies the weights and the average lengthens as training goes on (power 0.75, max 0.9999).
    Trainable parameters are averaged; buffers (normaliser statistics) and frozen parameters are copied.
    `model` is the averaged copy itself (eval mode, no gradients): the policy that gets saved and validated.
    """

    def __init__(self, model, power=0.75, max_decay=0.9999):
        self.power, self.max_decay = float(power), float(max_decay)
        self.updates = 0  # k
        self.model = copy.deepcopy(model).eval().requires_grad_(False)

    def decay(self, k=None):
        k = self.updates if k is None else k
        return min(self.max_decay, 1.0 - (1.0 + k) ** -self.power)

    @torch.no_grad()
    def update(self, model):
        """Fold `model`'s current weights into the average; returns the decay used."""
        decay = self.decay()
        ema_params = dict(self.model.named_parameters())
        averaged, current = [], []
        for name, p in model.named_parameters():
            if p.requires_grad and p.is_floating_point():
                averaged.append(ema_params[name])
                current.append(p.detach())
            else:
                ema_params[name].copy_(p)
        if averaged:
            # ema <- decay * ema + (1 - decay) * p, all tensors in one fused call
            torch._foreach_lerp_(averaged, current, 1.0 - decay)
        ema_buffers = dict(self.model.named_buffers())
        for name, b in model.named_buffers():
            ema_buffers[name].copy_(b)
        self.updates += 1
        return decay

    def copy_to(self, model):
        """Load the averaged weights into `model` (same architecture)."""
        model.load_state_dict(self.model.state_dict())

    def state_dict(self):
        return {"updates": self.updates, "power": self.power, "max_decay": self.max_decay,
                "weights": self.model.state_dict()}

    def load_state_dict(self, state):
        self.model.load_state_dict(state["weights"])
        self.updates = int(state["updates"])
        self.power, self.max_decay = float(state["power"]), float(state["max_decay"])


# ---------------------------------------------------------------- schedule, shuffling, RNG
def make_lr_schedule(optimizer, config):
    """Linear warm-up from 0 over warmup_steps, then a half cosine to 0 at train_steps.

    diffusers' implementation, the one Diffusion Policy trains with; a LambdaLR whose state_dict is
    only its step counter, so a resumed run rebuilds it from the config and loads the counter.
    """
    from diffusers.optimization import get_cosine_schedule_with_warmup  # here: importing diffusers costs ~1.5 s

    return get_cosine_schedule_with_warmup(optimizer, config.warmup_steps, config.train_steps)


class ShuffleSampler(Sampler):
    """A fresh permutation of range(n) each epoch, drawn from its own generator; resumable mid-epoch.

    DataLoader's RandomSampler draws the whole epoch's permutation up front, so its generator state
    mid-epoch cannot replay the rest of the epoch; this one remembers the state the epoch started from.
    """

    def __init__(self, n, seed):
        self.n = n
        self.generator = torch.Generator().manual_seed(seed)
        self.epoch_state = self.generator.get_state()
        self.start = 0  # samples of the epoch already consumed (skipped once, after a resume)

    def __len__(self):
        return self.n

    def __iter__(self):
        self.epoch_state = self.generator.get_state()
        order = torch.randperm(self.n, generator=self.generator)[self.start:].tolist()
        self.start = 0
        return iter(order)

    def state_dict(self, consumed):
        return {"epoch_state": self.epoch_state, "consumed": int(consumed)}

    def load_state_dict(self, state):
        self.generator.set_state(state["epoch_state"])
        self.epoch_state = state["epoch_state"]
        self.start = int(state["consumed"])


def seed_everything(seed):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)  # CPU and every CUDA device


def _uses_cuda(device):
    return torch.device(device).type == "cuda" and torch.cuda.is_available()


def _rng_state(device):
    """torch / CUDA / numpy / python RNG states as tensors and plain values (torch.load weights_only)."""
    _, key, pos, has_gauss, gauss = np.random.get_state()
    state = {"torch": torch.get_rng_state(), "python": random.getstate(),
             "numpy": {"key": torch.from_numpy(key.astype(np.int64)), "pos": int(pos),
                       "has_gauss": int(has_gauss), "gauss": float(gauss)}}
    if _uses_cuda(device):
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def _set_rng_state(state, device):
    torch.set_rng_state(state["torch"])
    version, internal, gauss_next = state["python"]
    random.setstate((version, tuple(internal), gauss_next))
    n = state["numpy"]
    np.random.set_state(("MT19937", n["key"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["gauss"]))
    if "cuda" in state and _uses_cuda(device):
        torch.cuda.set_rng_state_all(state["cuda"])


@contextmanager
def _isolated_rng(seed, device):
    """Seed every RNG for the block and restore them afterwards: validation never shifts training's draws."""
    saved = _rng_state(device)
    seed_everything(seed)
    try:
        yield
    finally:
        _set_rng_state(saved, device)


# ---------------------------------------------------------------- batches
def _leaves(batch, prefix=""):
    """(name, value) of every leaf of a nested dict batch; name reads like batch['obs']['proprio']."""
    if isinstance(batch, dict):
        for key, value in batch.items():
            yield from _leaves(value, f"{prefix}[{key!r}]")
    else:
        yield prefix, batch


def check_finite(batch, step, what="batch"):
    """ValueError naming the key and the step if any floating tensor of the batch holds NaN or Inf."""
    for name, value in _leaves(batch):
        if torch.is_tensor(value) and value.is_floating_point() and not torch.isfinite(value).all():
            raise ValueError(f"non-finite values (NaN/Inf) in {what}{name} at step {step}: refusing to train "
                             f"on them; check the dataset")


def _to_device(batch, device):
    if isinstance(batch, dict):
        return {k: _to_device(v, device) for k, v in batch.items()}
    return batch.to(device, non_blocking=True) if torch.is_tensor(batch) else batch


def _batch_size(batch):
    for _, value in _leaves(batch):
        if torch.is_tensor(value) and value.ndim:
            return int(value.shape[0])
    raise ValueError("a batch without any tensor: the dataset must return dicts of tensors")


@torch.no_grad()
def validation_loss(model, val_loader, device, step):
    """Mean loss of `model` (eval mode) over at most VAL_BATCHES batches, with fixed noise draws."""
    was_training = model.training
    model.eval()
    total, count = 0.0, 0
    with _isolated_rng(VAL_SEED, device):
        for i, batch in enumerate(val_loader):
            if i >= VAL_BATCHES:
                break
            check_finite(batch, step, "validation batch")
            loss, _ = model.loss(_to_device(batch, device))
            n = _batch_size(batch)
            total, count = total + float(loss) * n, count + n
    model.train(was_training)
    return total / count if count else float("nan")


# ---------------------------------------------------------------- log.csv
class _CsvLog:
    """log.csv: the LOG_COLUMNS, then the policy's loss terms (fixed by the first row written)."""

    def __init__(self, path, resume_step=None):
        self.path, self.columns = Path(path), None
        if resume_step is None or not self.path.exists():
            self.path.unlink(missing_ok=True)
            return
        with open(self.path, newline="") as f:
            reader = csv.DictReader(f)
            self.columns = reader.fieldnames
            rows = [r for r in reader if _row_step(r) is not None and _row_step(r) <= resume_step]
        if not self.columns:
            self.columns = None
            self.path.unlink()
            return
        text = io.StringIO()
        writer = csv.DictWriter(text, self.columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_text(self.path, text.getvalue())  # rows past the resumed step belong to the killed run

    def write(self, row):
        new = self.columns is None
        if new:
            self.columns = list(LOG_COLUMNS) + sorted(k for k in row if k not in LOG_COLUMNS)
        with open(self.path, "a", newline="") as f:
            writer = csv.DictWriter(f, self.columns, restval="", extrasaction="ignore", lineterminator="\n")
            if new:
                writer.writeheader()
            writer.writerow(row)


def _row_step(row):
    try:
        return int(row["step"])
    except (TypeError, ValueError, KeyError):
        return None  # a half-written last line of a killed run


class _Window:
    """Means of the loss and the policy's loss terms since the last log row."""

    def __init__(self):
        self.steps, self.samples, self.loss, self.terms = 0, 0, 0.0, {}
        self.started = time.perf_counter()

    def add(self, loss, logs, samples):
        self.steps, self.samples, self.loss = self.steps + 1, self.samples + samples, self.loss + loss
        for key, value in logs.items():
            self.terms[key] = self.terms.get(key, 0.0) + float(value)

    def row(self, step, lr, elapsed):
        seconds = max(time.perf_counter() - self.started, 1e-9)
        row = {key: value / self.steps for key, value in self.terms.items() if key not in LOG_COLUMNS}
        row.update(step=step, loss=self.loss / self.steps, lr=lr, samples_per_s=round(self.samples / seconds, 1),
                   elapsed_s=round(elapsed, 3))
        return row


# ---------------------------------------------------------------- train_state.pt
def _config_dict(config):
    return json.loads(json.dumps(config.to_dict()))  # tuples -> lists, as stored


def read_train_state(path, policy, config):
    """The saved training state; clear errors for a missing, corrupt, foreign or incompatible one."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no training state to resume from; start a new run without --resume")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated archive, garbage, foreign pickles
        raise ValueError(f"{path}: corrupt or unreadable training state ({e}); delete it to start over, "
                         f"or choose another --out") from None
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
        raise ValueError(f"{path}: not a phaforce-bench training state (expected format {STATE_FORMAT!r})")
    if state["method"] != policy.name:
        raise ValueError(f"{path}: a {state['method']!r} run, cannot resume it with {policy.name!r}")
    saved, now = state["config"], _config_dict(config)
    changed = sorted(k for k in set(saved) | set(now) if k not in RESUMABLE_CHANGES and saved.get(k) != now.get(k))
    if changed:
        diff = ", ".join(f"{k}: {saved.get(k)!r} -> {now.get(k)!r}" for k in changed)
        raise ValueError(f"{path}: the run was started with another config ({diff}); only "
                         f"{', '.join(RESUMABLE_CHANGES)} may change on resume")
    return state


def _load_weights(module, weights, path):
    try:
        module.load_state_dict(weights, strict=True)
    except RuntimeError as e:
        raise ValueError(f"{path}: weights do not match this {module.name!r} network: {e}") from None


# ---------------------------------------------------------------- train
def train(policy, train_data, out_dir, config=None, val_data=None, resume=False, progress=True, device="cpu",
          log=print):
    """Train `policy` on `train_data` for config.train_steps optimiser steps; returns a summary dict.

    policy: a phaforce_bench.policy.Policy; `policy.loss(batch)` -> (loss (), logs {name: float}).
    train_data / val_data: torch Datasets of dicts of tensors (nested one level, e.g. batch["obs"]["proprio"]).
    config: a PolicyConfig (default policy.config): batch_size, lr, weight_decay, betas, warmup_steps,
        train_steps, ema_power, ema_max_decay, checkpoint_every, seed.
    resume: continue from out_dir/train_state.pt; without it an out_dir holding one is refused.
    Returns {"steps", "final_loss" (mean training loss of the last log row), "wall_time_s" and
    "samples_per_s" (over all sessions of the run), "out_dir"}.
    """
    from tqdm import tqdm

    config = config if config is not None else policy.config
    _check_config(config, train_data)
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
    params = [p for p in policy.parameters() if p.requires_grad]
    if not params:
        raise ValueError(f"{policy.name}: no trainable parameters")
    optimizer = torch.optim.AdamW(params, lr=config.lr, betas=tuple(config.betas), weight_decay=config.weight_decay)
    scheduler = make_lr_schedule(optimizer, config)
    sampler = ShuffleSampler(len(train_data), config.seed)
    batch_size = config.batch_size
    # The DataLoader's own generator only seeds workers (none here); passing one keeps it off the global RNG.
    loader = DataLoader(train_data, batch_size=batch_size, sampler=sampler, drop_last=len(train_data) > batch_size,
                        num_workers=0, generator=torch.Generator(), pin_memory=_uses_cuda(device))
    val_loader = None
    if val_data is not None and len(val_data):
        val_loader = DataLoader(val_data, batch_size=batch_size, shuffle=False, num_workers=0,
                                generator=torch.Generator())

    step, samples_seen, elapsed_before, last_loss, last_val = 0, 0, 0.0, float("nan"), None
    batches_in_epoch, smoothed = 0, None
    if state is not None:
        _load_weights(policy, state["model"], state_path)
    ema = EMA(policy, power=config.ema_power, max_decay=config.ema_max_decay)
    if state is not None:
        ema.load_state_dict(state["ema"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        sampler.load_state_dict(state["sampler"])
        step, samples_seen, elapsed_before = int(state["step"]), int(state["samples_seen"]), float(state["elapsed_s"])
        last_loss, last_val, smoothed = state["final_loss"], state["val_loss"], state["smoothed_loss"]
        batches_in_epoch = state["sampler"]["consumed"] // batch_size
        _set_rng_state(state["rng"], device)
    csv_log = _CsvLog(out_dir / LOG_FILE, resume_step=step if state is not None else None)

    total = config.train_steps
    log_every = max(1, config.checkpoint_every // ROWS_PER_CHECKPOINT)
    n_params = sum(p.numel() for p in params)
    log(f"train {policy.name}: {n_params:,} parameters, {len(train_data)} training samples, batch {batch_size}, "
        f"steps {step} -> {total} on {device}; writing {out_dir}")

    def checkpoint(elapsed):
        meta = {"step": step, "train_samples": len(train_data), "samples_seen": samples_seen,
                "wall_time_s": elapsed, "final_loss": last_loss, "val_loss": last_val}
        save_policy(ema.model, out_dir / POLICY_FILE, meta)
        train_state = {
            "format": STATE_FORMAT, "method": policy.name, "config": _config_dict(config),
            "step": step, "samples_seen": samples_seen, "elapsed_s": elapsed,
            "final_loss": last_loss, "val_loss": last_val, "smoothed_loss": smoothed,
            "model": policy.state_dict(), "ema": ema.state_dict(), "optimizer": optimizer.state_dict(),
            "scheduler": scheduler.state_dict(), "sampler": sampler.state_dict(batches_in_epoch * batch_size),
            "rng": _rng_state(device),
        }
        buf = io.BytesIO()
        torch.save(train_state, buf)
        atomic_write_bytes(state_path, buf.getvalue())

    started = time.perf_counter()
    window = _Window()
    bar = tqdm(total=total, initial=min(step, total), desc=f"train {policy.name}", unit="step",
               dynamic_ncols=True, disable=not progress)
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
            loss, logs = policy.loss(_to_device(batch, device))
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
            is_checkpoint = step % config.checkpoint_every == 0 or step == total
            if step % log_every == 0 or is_checkpoint:
                row = window.row(step, lr, elapsed)
                last_loss = row["loss"]
                if is_checkpoint and val_loader is not None:
                    last_val = row["val_loss"] = validation_loss(ema.model, val_loader, device, step)
                csv_log.write(row)
                window = _Window()
            if is_checkpoint:
                checkpoint(elapsed_before + time.perf_counter() - started)
    except KeyboardInterrupt:
        log(f"train {policy.name}: interrupted at step {step}; resume continues from the last checkpoint")
        raise
    finally:
        bar.close()

    wall = elapsed_before + time.perf_counter() - started
    if state is not None and int(state["step"]) >= total:
        wall = elapsed_before  # nothing left to do: report the finished run
    summary = {"steps": step, "final_loss": last_loss, "wall_time_s": wall,
               "samples_per_s": samples_seen / wall if wall > 0 else float("nan"), "out_dir": str(out_dir)}
    val = f", val loss {last_val:.4g}" if last_val is not None else ""
    log(f"train {policy.name}: {step} steps in {wall:.1f} s ({summary['samples_per_s']:.0f} samples/s), "
        f"final loss {last_loss:.4g}{val}; EMA policy in {out_dir / POLICY_FILE}")
    return summary


def train_method(method, data, out_dir, task=None, profile="cpu", overrides=None, resume=False, progress=True,
                 log=print):
    """Train `method` on the dataset file `data` with a profile: the path of `phaforce-bench train`.

    The demonstrations are split 90 / 10 into training and validation (seeded by the config), the
    normaliser is fitted on the training split, and `train` runs. overrides: config fields set on top
    of the profile (e.g. {"train_steps": 800}). task: a registered task name or TaskSpec; the
    dataset must be of that task (default: the task the file records). Returns (policy, summary).
    """
    from phaforce_bench.data import SequenceDataset, split_demos
    from phaforce_bench.dataset import read_metadata
    from phaforce_bench.policy import apply_profile
    from phaforce_bench.registry import method_class
    from phaforce_bench.registry import get_task
    from phaforce_bench.spec import TaskSpec

    cls = method_class(method)
    config = apply_profile(cls.config_class(), profile)
    if overrides:
        config = type(config).from_dict({**config.to_dict(), **overrides})
    task = read_metadata(data)["task"] if task is None else task
    spec = task if isinstance(task, TaskSpec) else get_task(task)
    train_demos, val_demos = split_demos(data, val_fraction=0.1, seed=config.seed)
    kw = dict(task=spec, obs_mode=config.obs_mode, cameras=config.cameras, n_obs_steps=config.n_obs_steps,
              horizon=config.horizon, wrench_window=config.wrench_window,
              contact_future_window=config.contact_future_window, phase_offset=config.phase_offset)
    train_data = SequenceDataset(data, demos=train_demos, **kw)
    val_data = SequenceDataset(data, demos=val_demos, **kw) if val_demos else None
    policy = cls(config, train_data.shapes())
    policy.fit_normalizer(train_data.stats())
    summary = train(policy, train_data, out_dir, val_data=val_data, resume=resume, progress=progress, log=log)
    return policy, summary


def _check_config(config, train_data):
    for name in ("batch_size", "train_steps", "checkpoint_every"):
        if getattr(config, name) < 1:
            raise ValueError(f"{name} = {getattr(config, name)}: expected at least 1")
    if config.warmup_steps < 0:
        raise ValueError(f"warmup_steps = {config.warmup_steps}: expected 0 or more")
    if len(train_data) == 0:
        raise ValueError("the training dataset is empty")
