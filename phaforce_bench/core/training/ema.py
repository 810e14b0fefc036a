"""EMA of a model's weights on Diffusion Policy's warm-up schedule: the deployable policy."""

import copy

import torch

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
