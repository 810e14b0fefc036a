"""Per-key normalisation stored inside the saved policy (as buffers, so it travels with the weights).

Actions and low-dimensional observations: per-dimension min/max to [-1, 1] (Diffusion Policy).
Wrench: robust scaling, (x - median) / IQR per channel: contact spikes would squash a min/max range
so that free-space readings and light contact become indistinguishable.
"""

import numpy as np
import torch
from torch import nn

MIN_RANGE = 1e-4  # dimensions that never vary (e.g. a fixed quaternion component) map to ~0, not to inf


class FieldNormalizer(nn.Module):
    """y = (x - offset) / scale per dimension of one field; `mode` is "minmax" or "robust"."""

    def __init__(self, dim, mode="minmax"):
        super().__init__()
        if mode not in ("minmax", "robust"):
            raise ValueError(f"normalizer mode {mode!r}: expected 'minmax' or 'robust'")
        self.mode = mode
        self.register_buffer("offset", torch.zeros(dim))
        self.register_buffer("scale", torch.ones(dim))

    @torch.no_grad()
    def fit(self, data):
        """data: (N, dim) array of the field's values over the dataset."""
        x = np.asarray(data, dtype=np.float64).reshape(-1, self.offset.numel())
        if not np.all(np.isfinite(x)):
            raise ValueError("cannot fit a normalizer on data containing NaN or Inf")
        if self.mode == "minmax":
            lo, hi = x.min(0), x.max(0)
            offset, scale = (hi + lo) / 2, np.maximum((hi - lo) / 2, MIN_RANGE)
        else:
            q25, q50, q75 = np.percentile(x, [25, 50, 75], axis=0)
            offset, scale = q50, np.maximum(q75 - q25, MIN_RANGE)
        self.offset.copy_(torch.as_tensor(offset, dtype=self.offset.dtype))
        self.scale.copy_(torch.as_tensor(scale, dtype=self.scale.dtype))
        return self

    def normalize(self, x):
        return (x - self.offset) / self.scale

    def unnormalize(self, y):
        return y * self.scale + self.offset


class Normalizer(nn.ModuleDict):
    """A FieldNormalizer per key: Normalizer({"action": ("minmax", 10), "wrench": ("robust", 6)})."""

    def __init__(self, fields):
        super().__init__({k: FieldNormalizer(dim, mode) for k, (mode, dim) in fields.items()})

    def fit(self, data):
        for key, values in data.items():
            self[key].fit(values)
        return self

    def normalize(self, key, x):
        return self[key].normalize(x)

    def unnormalize(self, key, y):
        return self[key].unnormalize(y)


def planner_normalizer(action_dim, proprio_dim, state_dim=None):
    """The fields every planner normalises: actions and s_t by min/max, the wrench robustly, and the perceived
    object state by min/max where there is one (state mode, `state_dim`)."""
    fields = {"action": ("minmax", action_dim), "proprio": ("minmax", proprio_dim), "wrench": ("robust", 6)}
    if state_dim is not None:
        fields["object_state"] = ("minmax", state_dim)
    return Normalizer(fields)
