"""Fast, the phase-routed residual corrector (paper Sec. III-D), evaluated at f_c = 24 Hz without images.

    c_t = pi_fast(o_t^c, h_t^slow, p_t^c, p_t) in R^6                     Eq. fast_c
    delta_xi_t = p_t^c (sum_k p_t^(k) B_k) c_t                            Eq. fast_delta_xi
    delta_xi*_t = p_t^c sum_k p_t^(k) delta_xi*_{t,k}                      Eq. fast_teacher_mix
    L_fast = E || delta_xi_t - delta_xi*_t ||_1                           Eq. fast_loss

B_k = diag(m_k) and the teachers delta_xi*_{t,k} come from the task declaration (TaskSpec). The network
predicts c_t in units of RESIDUAL_SCALE (the teacher gain times a typical load per channel) and the L1 loss is
taken in those units, so that metres and radians weigh alike (the paper's plain L1 over raw metres and
radians would be dominated by the rotation channels, whose residuals are ~30x larger in number).
"""

import torch
from torch import nn

from phaforce_bench.core.nn.force import ForceEncoder
from phaforce_bench.lib.spec import ALPHA

# Per-channel unit of c_t: alpha_i x 10 N (x y z) or x 0.5 N m (roll pitch yaw), i.e. the teacher's step at a
# typical contact load: 0.5 mm and 0.015 rad per control step.
RESIDUAL_SCALE = torch.tensor(ALPHA * ([10.0] * 3 + [0.5] * 3), dtype=torch.float32)
HISTORY_POSITION_UNIT = 0.01  # m: h_t^slow positions are given relative to the TCP, in cm (the gap to the commanded
# pose, which at test includes Fast's standing offset: modeling_phaforce.py)


def slow_history_features(action_history, width, proprio):
    """h_t^slow as features: each step's commanded position relative to the current TCP (cm, world axes) and its
    width. action_history (B, n_hist, 10) raw, width (B, n_hist, 1) normalised, proprio (B, P) raw -> (B, n_hist * 4)."""
    rel = (action_history[..., :3] - proprio[:, None, :3]) / HISTORY_POSITION_UNIT
    return torch.cat((rel, width), dim=-1).flatten(1)


class FastCorrector(nn.Module):
    """(wrench_hist (B, H_w, 6) normalised, proprio (B, P) normalised, h_slow features (B, Dh), p^c (B,), p_t (B, K))
    -> c_t (B, 6), in metres / radians per control step."""

    def __init__(self, proprio_dim, history_dim, num_phases, hidden=128, force_hidden=32, d_force=256):
        super().__init__()
        self.force_encoder = ForceEncoder(d_token=force_hidden, d_pooled=d_force, hidden=force_hidden)
        self.net = nn.Sequential(nn.Linear(d_force + 6 + proprio_dim + history_dim + 1 + num_phases, hidden), nn.Mish(),
                                 nn.Linear(hidden, hidden), nn.Mish(), nn.Linear(hidden, 6))
        self.register_buffer("scale", RESIDUAL_SCALE.clone(), persistent=False)

    def forward(self, wrench_hist, proprio, history, contact_prob, phase_belief):
        f_emb = self.force_encoder(wrench_hist)[1]
        x = torch.cat((f_emb, wrench_hist[:, -1], proprio, history, contact_prob[:, None], phase_belief), dim=-1)
        return self.net(x) * self.scale  # c_t


def route(channel_residual, phase_belief, contact_prob, masks):
    """delta_xi_t = p^c (sum_k p^(k) B_k) c_t (Eq. fast_delta_xi): (B, 6), (B, K), (B,), masks m_k (K, 6) -> (B, 6)."""
    return contact_prob[:, None] * (phase_belief @ masks) * channel_residual


def mixed_teacher(teacher_targets, phase_belief, contact_prob):
    """delta_xi*_t = p^c sum_k p^(k) delta_xi*_{t,k} (Eq. fast_teacher_mix): (B, K, 6), (B, K), (B,) -> (B, 6)."""
    return contact_prob[:, None] * torch.einsum("bk,bkc->bc", phase_belief, teacher_targets)


def fast_loss(delta_xi, target):
    """L_fast = E ||delta_xi - delta_xi*||_1 (Eq. fast_loss), per channel in units of RESIDUAL_SCALE."""
    scale = RESIDUAL_SCALE.to(delta_xi.device)
    return (((delta_xi - target) / scale).abs().sum(-1)).mean()
