"""A gripper-level head: the gripper command of each chunk step as a classification over the task's levels.

Diffusion over the width channel blends the demonstrations' two gripper modes (open / closed): on
their own observations, sampled chunks command widths well below "open" while the demonstrations
hold it open (phaforce-bench diag openloop-gripper). Predicting the level as a class from the same condition
keeps the gripper command one of the declared levels, chosen by argmax, never in between.

    logits = GripperLevelHead(cond)          cond (B, D) -> (B, H_a, K)
"""

import torch
from torch import nn
from torch.nn import functional as F


class GripperLevelHead(nn.Module):
    def __init__(self, cond_dim, horizon, levels, hidden=256):
        super().__init__()
        self.horizon = horizon
        self.register_buffer("levels", torch.as_tensor(tuple(levels), dtype=torch.float32))  # (K,) m
        self.net = nn.Sequential(nn.Linear(cond_dim, hidden), nn.Mish(), nn.Linear(hidden, horizon * len(levels)))

    def forward(self, cond):
        return self.net(cond).reshape(len(cond), self.horizon, len(self.levels))  # (B, H_a, K)

    def level_index(self, width):
        """Nearest declared level of each width (m): (B, H_a) -> (B, H_a) long."""
        return torch.argmin((width[..., None] - self.levels).abs(), dim=-1)

    def loss(self, cond, width):
        """Cross-entropy of the predicted levels against the demonstrated widths (B, H_a), in m."""
        logits = self(cond)
        return F.cross_entropy(logits.flatten(0, 1), self.level_index(width).flatten())

    def widths(self, cond):
        """The most likely level of each chunk step: (B, D) -> (B, H_a) in m."""
        return self.levels[self(cond).argmax(-1)]
