"""Every RNG the training reads (torch, CUDA, numpy, python): seeding, saving, restoring."""

import random
from contextlib import contextmanager

import numpy as np
import torch

def seed_everything(seed):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)  # CPU and every CUDA device


def uses_cuda(device):
    return torch.device(device).type == "cuda" and torch.cuda.is_available()


def rng_state(device):
    """torch / CUDA / numpy / python RNG states as tensors and plain values (torch.load weights_only)."""
    _, key, pos, has_gauss, gauss = np.random.get_state()
    state = {"torch": torch.get_rng_state(), "python": random.getstate(),
             "numpy": {"key": torch.from_numpy(key.astype(np.int64)), "pos": int(pos),
                       "has_gauss": int(has_gauss), "gauss": float(gauss)}}
    if uses_cuda(device):
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state, device):
    torch.set_rng_state(state["torch"])
    version, internal, gauss_next = state["python"]
    random.setstate((version, tuple(internal), gauss_next))
    n = state["numpy"]
    np.random.set_state(("MT19937", n["key"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["gauss"]))
    if "cuda" in state and uses_cuda(device):
        torch.cuda.set_rng_state_all(state["cuda"])


@contextmanager
def isolated_rng(seed, device):
    """Seed every RNG for the block and restore them afterwards: validation never shifts training's draws."""
    saved = rng_state(device)
    seed_everything(seed)
    try:
        yield
    finally:
        set_rng_state(saved, device)
