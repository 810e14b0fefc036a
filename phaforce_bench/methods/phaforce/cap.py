"""CAP, the contact-aware phase predictor (paper Sec. III-B), evaluated at f_c = 24 Hz.

    o_t^p -> (visual feature | state feature, f_t^emb, s_t) -> MLP -> l^c (1), l^phi (K)
    p_t^c = sigmoid(l^c),  p_t = softmax(l^phi)
    L_CAP = BCE(y_t^c, l^c) + lambda_phi CE(y_t^phase, l^phi)             Eq. cap_loss

trained for anticipation: y_t^c = OR_{i=1..K_f} contact_{t+i}, y_t^phase = phase_{t+delta} (the dataset's
"label_targets", phaforce_bench.core.data). CAP has its own encoders (per-view ResNet-18s without weight sharing
in image mode, an MLP over the perceived object state in state mode) and its own instance of the shared TCN
force encoder design: it trains first and is frozen before Slow and Fast train on its outputs.
"""

import torch
from torch import nn
from torch.nn import functional as F

from phaforce_bench.core.nn.force import ForceEncoder
from phaforce_bench.core.nn.vision import MultiViewEncoder, StateEncoder


class ContactAwarePhasePredictor(nn.Module):
    """One observation frame (normalised) -> (contact logit l^c (B,), phase logits l^phi (B, K))."""

    def __init__(self, num_phases, proprio_dim, state_dim=None, views=(), hidden=256, force_hidden=128, d_force=256,
                 vision_width=64):
        super().__init__()
        if views:
            self.visual_encoder = MultiViewEncoder(views, width=vision_width)
        else:
            self.visual_encoder = StateEncoder(state_dim, hidden)
        self.views = tuple(views)
        self.force_encoder = ForceEncoder(d_token=force_hidden, d_pooled=d_force, hidden=force_hidden)
        self.fuse = nn.Sequential(nn.Linear(self.visual_encoder.out_dim + d_force + proprio_dim, hidden), nn.Mish(),
                                  nn.Linear(hidden, hidden), nn.Mish())
        self.contact_head = nn.Linear(hidden, 1)  # l^c
        self.phase_head = nn.Linear(hidden, num_phases)  # l^phi

    def forward(self, visual, wrench_hist, proprio):
        """visual: dict of (B, H, W, 3) uint8 views | (B, D) normalised object state; wrench_hist (B, H_w, 6) and
        proprio (B, P) normalised -> (l^c (B,), l^phi (B, K))."""
        f_emb = self.force_encoder(wrench_hist)[1]  # f_t^emb (B, d_f)
        h = self.fuse(torch.cat((self.visual_encoder(visual), f_emb, proprio), dim=-1))
        return self.contact_head(h)[:, 0], self.phase_head(h)


def cap_loss(contact_logit, phase_logits, contact_target, phase_target, phase_weight):
    """L_CAP = BCE(y^c, l^c) + lambda_phi CE(y^phase, l^phi) (Eq. cap_loss); returns (loss, bce, ce)."""
    bce = F.binary_cross_entropy_with_logits(contact_logit, contact_target.float())
    ce = F.cross_entropy(phase_logits, phase_target.long())
    return bce + phase_weight * ce, bce, ce
