"""The learning-rate schedule and the resumable shuffling sampler."""

import torch
from torch.utils.data import Sampler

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
