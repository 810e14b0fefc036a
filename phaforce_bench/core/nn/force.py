"""The force encoder of paper Sec. III-B, shared by CAP, Slow and Fast.

A TCN: dilated 1-D convolutions with residual connections over the wrench history
w_t^hist (B, H_w, 6). It returns per-step force tokens F_t (B, H_w, d) for Slow's cross-attention
and a pooled embedding f_t^emb (B, d_f) for CAP and Fast. Convolutions are causal (left padding):
the token of step t - i sees only samples up to t - i, so a token never looks into its own future.
Dilations 1, 2, 4, 8, kernel 3, two convolutions per block: a 61-step receptive field, so the
newest token sees the whole 36-step window.
"""

import torch
from torch import nn
from torch.nn import functional as F

from phaforce_bench.core.nn.tracing import FrozenInference, trace


class CausalConv1d(nn.Conv1d):
    def __init__(self, c_in, c_out, kernel, dilation):
        super().__init__(c_in, c_out, kernel, dilation=dilation)
        self.left_pad = (kernel - 1) * dilation

    def forward(self, x):
        return super().forward(F.pad(x, (self.left_pad, 0)))


class StepNorm(nn.LayerNorm):
    """LayerNorm over channels at each step: (B, C, T). GroupNorm would pool statistics over time
    and leak future samples into past tokens."""

    def forward(self, x):
        # contiguous(): Mish's backward on the transposed (strided) layout is far slower on a CPU, and it
        # makes up much of the TCN's training step (docs/performance.md).
        return super().forward(x.transpose(1, 2)).transpose(1, 2).contiguous()


class TemporalBlock(nn.Module):
    def __init__(self, channels, kernel, dilation):
        super().__init__()
        self.conv1 = CausalConv1d(channels, channels, kernel, dilation)
        self.conv2 = CausalConv1d(channels, channels, kernel, dilation)
        self.norm1 = StepNorm(channels)
        self.norm2 = StepNorm(channels)

    def forward(self, x):
        out = F.mish(self.norm1(self.conv1(x)))
        out = self.norm2(self.conv2(out))
        return F.mish(out + x)


class ForceEncoder(FrozenInference, nn.Module):
    """TCN over the wrench history: (B, H_w, 6) -> tokens (B, H_w, d_token), pooled (B, d_pooled)."""

    def __init__(self, d_token=1536, d_pooled=256, hidden=128, kernel=3, dilations=(1, 2, 4, 8), wrench_dim=6):
        super().__init__()
        self.inp = nn.Conv1d(wrench_dim, hidden, 1)
        self.blocks = nn.Sequential(*[TemporalBlock(hidden, kernel, d) for d in dilations])
        self.to_tokens = nn.Linear(hidden, d_token)  # f_{t-i} in R^d
        self.to_pooled = nn.Linear(2 * hidden, d_pooled)  # f_t^emb in R^{d_f}
        self.receptive_field = 1 + 2 * (kernel - 1) * sum(dilations)
        self.d_token, self.d_pooled = d_token, d_pooled

    def forward(self, wrench_hist):
        if self.use_frozen():  # after optimize_for_inference(): a frozen trace of encode()
            return self.frozen(lambda inputs: trace(_Eager(self), inputs), wrench_hist)(wrench_hist)
        return self.encode(wrench_hist)

    def encode(self, wrench_hist):
        h = self.blocks(self.inp(wrench_hist.transpose(1, 2)))  # (B, hidden, H_w)
        tokens = self.to_tokens(h.transpose(1, 2))  # (B, H_w, d)
        # Temporal pooling: the newest step (most reactive) beside the window mean (context).
        pooled = self.to_pooled(torch.cat((h[:, :, -1], h.mean(dim=2)), dim=-1))  # (B, d_f)
        return tokens, pooled


class _Eager(nn.Module):
    """ForceEncoder.encode as a module: what optimize_for_inference traces."""

    def __init__(self, encoder):
        super().__init__()
        self.encoder = encoder

    def forward(self, wrench_hist):
        return self.encoder.encode(wrench_hist)
