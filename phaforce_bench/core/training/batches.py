"""Batches of nested dicts of tensors: finiteness checks, device moves, the validation loss."""

import torch

from phaforce_bench.core.training.rng import isolated_rng

VAL_BATCHES = 4  # validation loss over at most this many batches: a trend, not an evaluation
VAL_SEED = 12345  # validation draws the same diffusion noise at every checkpoint, so its values compare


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


def to_device(batch, device):
    if isinstance(batch, dict):
        return {k: to_device(v, device) for k, v in batch.items()}
    return batch.to(device, non_blocking=True) if torch.is_tensor(batch) else batch


def batch_size(batch):
    for _, value in _leaves(batch):
        if torch.is_tensor(value) and value.ndim:
            return int(value.shape[0])
    raise ValueError("a batch without any tensor: the dataset must return dicts of tensors")


@torch.no_grad()
def validation_loss(model, val_loader, device, step, stage="main"):
    """Mean loss of `model` (eval mode) of training stage `stage` over at most VAL_BATCHES batches, with
    fixed noise draws."""
    was_training = model.training
    model.eval()
    total, count = 0.0, 0
    with isolated_rng(VAL_SEED, device):
        for i, batch in enumerate(val_loader):
            if i >= VAL_BATCHES:
                break
            check_finite(batch, step, "validation batch")
            loss, _ = model.stage_loss(stage, to_device(batch, device))
            n = batch_size(batch)
            total, count = total + float(loss) * n, count + n
    model.train(was_training)
    return total / count if count else float("nan")
