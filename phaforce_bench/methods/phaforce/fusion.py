"""Slow's dual-gated vision-force fusion (paper Sec. III-C, Eqs. slow_attn .. slow_fused).

    Q = v_t W_Q,  K = F_t W_K,  V = F_t W_V                         one query (the visual token), H_w keys
    Attn_h = softmax(Q_h K_h^T / sqrt(d_k)) V_h                      Eq. slow_attn, per head, d_k = d / H
    g^head = sigmoid(MLP(p_t)) in [0, 1]^H                          Eq. slow_head_gate
    Delta_t = W_O [g^head(1) Attn_1; ...; g^head(H) Attn_H]          Eq. slow_mh_attn
    Delta_perp = Delta - <Delta, v> / (<v, v> + eps) v               Eq. slow_orth (ORI)
    v'_t = v_t + alpha * g^c * Delta_perp,  g^c = p_t^c              Eq. slow_fused

alpha is a learnable scalar clipped to [ALPHA_MIN, ALPHA_MAX] (the paper: "clipped to a bounded range"; the
range is ours). With `orthogonal=False` (the w/o ORI ablation) the output is Delta_t itself.
"""

import torch
from torch import nn
from torch.nn import functional as F

ORTHO_EPS = 1e-6  # epsilon of Eq. slow_orth
ALPHA_INIT, ALPHA_MIN, ALPHA_MAX = 1.0, 0.0, 2.0  # alpha of Eq. slow_fused: initial value and clip range
GATE_HIDDEN = 64  # the head gate's MLP width (not given in the paper)


def orthogonal_residual(delta, v, eps=ORTHO_EPS):
    """Delta_perp = Delta - <Delta, v> / (<v, v> + eps) v (Eq. slow_orth): (..., d), (..., d) -> (..., d)."""
    coeff = (delta * v).sum(-1, keepdim=True) / ((v * v).sum(-1, keepdim=True) + eps)
    return delta - coeff * v


class DualGatedFusion(nn.Module):
    """v_t (B, d), F_t (B, H_w, d), p_t (B, K), p_t^c (B, 1) -> fused token v'_t (B, d) (Delta_t without ORI)."""

    def __init__(self, d_model, num_heads, num_phases, orthogonal=True):
        super().__init__()
        if d_model % num_heads:
            raise ValueError(f"d_model={d_model} is not divisible by num_heads={num_heads} (d_k = d / H)")
        self.num_heads, self.d_k = num_heads, d_model // num_heads
        self.orthogonal = orthogonal
        self.w_q = nn.Linear(d_model, d_model, bias=False)  # W_Q of all heads
        self.w_k = nn.Linear(d_model, d_model, bias=False)
        self.w_v = nn.Linear(d_model, d_model, bias=False)
        self.w_o = nn.Linear(d_model, d_model)  # W_O
        self.head_gate = nn.Sequential(nn.Linear(num_phases, GATE_HIDDEN), nn.Mish(), nn.Linear(GATE_HIDDEN, num_heads))
        self.alpha = nn.Parameter(torch.tensor(ALPHA_INIT))  # alpha (clipped in forward)

    def head_gates(self, phase_belief):
        """g^head = sigmoid(MLP(p_t)): (B, K) -> (B, H)."""
        return torch.sigmoid(self.head_gate(phase_belief))

    def cross_attention(self, v, force_tokens, phase_belief):
        """Delta_t (Eq. slow_mh_attn): the head-gated multi-head attention of the visual query over the force tokens."""
        b, n, _ = force_tokens.shape
        q = self.w_q(v).view(b, self.num_heads, 1, self.d_k)  # (B, H, 1, d_k)
        k = self.w_k(force_tokens).view(b, n, self.num_heads, self.d_k).transpose(1, 2)  # (B, H, H_w, d_k)
        val = self.w_v(force_tokens).view(b, n, self.num_heads, self.d_k).transpose(1, 2)
        heads = F.scaled_dot_product_attention(q, k, val)  # softmax(QK^T / sqrt(d_k)) V: (B, H, 1, d_k)
        heads = heads * self.head_gates(phase_belief)[:, :, None, None]  # g^head(h) Attn_h
        return self.w_o(heads.reshape(b, self.num_heads * self.d_k))  # (B, d)

    def forward(self, v, force_tokens, phase_belief, contact_prob):
        delta = self.cross_attention(v, force_tokens, phase_belief)
        if not self.orthogonal:  # w/o ORI: Delta_t replaces the fused token
            return delta
        alpha = self.alpha.clamp(ALPHA_MIN, ALPHA_MAX)
        return v + alpha * contact_prob * orthogonal_residual(delta, v)  # v'_t (Eq. slow_fused)
