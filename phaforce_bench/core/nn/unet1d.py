"""The noise-prediction network: a 1-D conditional U-Net with FiLM conditioning (Diffusion Policy design).

Residual Conv1d blocks (GroupNorm, Mish); every block is modulated by the global condition (the
diffusion step embedding concatenated with the observation features) through FiLM scale and bias.

Inference precomputes the modulations. A block's FiLM layer is Linear(Mish(cat(step, obs))); since
Mish acts elementwise it splits exactly into W_step Mish(step) + (W_obs Mish(obs) + b), so
`films(step_emb, global_cond)` broadcasts the K inference timesteps against the B observations once
per planning call and `denoise(x, modulation)` is left with the convolutions. On a CPU at batch 1 that
removes a third of the ops of each denoising step, and at the paper's size the observation half of
the FiLM weights (~45 % of the network) is read once instead of ten times.
"""

import math

import torch
from torch import nn
from torch.nn import functional as F


class SinusoidalPosEmb(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.dim = dim

    def forward(self, t):  # t: (B,) -> (B, dim)
        half = self.dim // 2
        freqs = torch.exp(-math.log(10000) * torch.arange(half, device=t.device) / (half - 1))
        args = t.float()[:, None] * freqs[None]
        return torch.cat((args.sin(), args.cos()), dim=-1)


class Conv1d(nn.Conv1d):
    """nn.Conv1d (same parameters) that runs a single-sample inference call as one im2col matmul.

    At batch 1 and horizons of 4-16 steps PyTorch's CPU convolution spends more time in setup than in
    arithmetic: the same product as one addmm takes a fraction of the time. Training and batched calls use the
    library convolution.
    """

    def forward(self, x):
        if (torch.is_grad_enabled() or x.shape[0] != 1 or self.stride != (1,) or self.dilation != (1,)
                or self.groups != 1 or self.padding_mode != "zeros" or isinstance(self.padding, str)):
            return super().forward(x)
        pad, k = self.padding[0], self.kernel_size[0]
        cols = F.pad(x[0], (pad, pad)).unfold(1, k, 1)  # (C_in, T, k)
        cols = cols.permute(1, 0, 2).reshape(cols.shape[1], -1)  # (T, C_in * k), matching the weight layout
        weight = self.weight.reshape(self.out_channels, -1).t()
        out = cols @ weight if self.bias is None else torch.addmm(self.bias, cols, weight)
        return out.t()[None]  # (1, C_out, T)


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish.  x: (B, C_in, T) -> (B, C_out, T)."""

    def __init__(self, c_in, c_out, kernel, groups=8):
        super().__init__()
        self.block = nn.Sequential(Conv1d(c_in, c_out, kernel, padding=kernel // 2), nn.GroupNorm(groups, c_out),
                                   nn.Mish())

    def forward(self, x):
        return self.block(x)


class ConditionalResidualBlock1D(nn.Module):
    """Two Conv1dBlocks with FiLM between them.  x: (B, C_in, T), scale and bias (B, C_out, 1) -> (B, C_out, T)."""

    def __init__(self, c_in, c_out, cond_dim, kernel=5, groups=8):
        super().__init__()
        self.blocks = nn.ModuleList([Conv1dBlock(c_in, c_out, kernel, groups), Conv1dBlock(c_out, c_out, kernel, groups)])
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out))  # per-channel scale and bias
        self.residual = Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()
        self.c_out = c_out

    def film_terms(self, step_emb, obs_cond):
        """FiLM (scale, bias), each (..., C_out, 1): step_emb (..., D_step) and obs_cond (..., Dg) broadcast."""
        linear, d_step = self.film[1], step_emb.shape[-1]
        film = (F.linear(F.mish(step_emb), linear.weight[:, :d_step])
                + F.linear(F.mish(obs_cond), linear.weight[:, d_step:], linear.bias))
        scale, bias = film.unsqueeze(-1).chunk(2, dim=-2)
        return scale, bias

    def forward(self, x, scale, bias):
        out = torch.addcmul(bias, scale, self.blocks[0](x))  # FiLM: scale * h + bias
        return self.blocks[1](out) + self.residual(x)


class ConditionalUnet1D(nn.Module):
    """eps_theta(x_k, k, cond).  x: (B, T, Da), timestep: (B,), global_cond: (B, Dg) -> (B, T, Da).

    T must be divisible by 2 ** (len(down_dims) - 1) (H_a = 16 with three levels).
    """

    def __init__(self, action_dim, global_cond_dim, down_dims=(256, 512, 1024), step_embed_dim=128, kernel=5,
                 groups=8):
        super().__init__()
        self.step_embed = nn.Sequential(SinusoidalPosEmb(step_embed_dim), nn.Linear(step_embed_dim, 4 * step_embed_dim),
                                        nn.Mish(), nn.Linear(4 * step_embed_dim, step_embed_dim))
        cond_dim = step_embed_dim + global_cond_dim
        dims = [action_dim, *down_dims]
        self.down = nn.ModuleList()
        for i, (c_in, c_out) in enumerate(zip(dims[:-1], dims[1:])):
            last = i == len(down_dims) - 1
            self.down.append(nn.ModuleList([
                ConditionalResidualBlock1D(c_in, c_out, cond_dim, kernel, groups),
                ConditionalResidualBlock1D(c_out, c_out, cond_dim, kernel, groups),
                nn.Conv1d(c_out, c_out, 3, 2, 1) if not last else nn.Identity(),
            ]))
        mid = down_dims[-1]
        self.mid = nn.ModuleList([ConditionalResidualBlock1D(mid, mid, cond_dim, kernel, groups),
                                  ConditionalResidualBlock1D(mid, mid, cond_dim, kernel, groups)])
        self.up = nn.ModuleList()
        for i, (c_out, c_in) in enumerate(zip(reversed(down_dims[:-1]), reversed(down_dims[1:]))):
            self.up.append(nn.ModuleList([
                ConditionalResidualBlock1D(2 * c_in, c_out, cond_dim, kernel, groups),
                ConditionalResidualBlock1D(c_out, c_out, cond_dim, kernel, groups),
                nn.ConvTranspose1d(c_out, c_out, 4, 2, 1),
            ]))
        self.final = nn.Sequential(Conv1dBlock(down_dims[0], down_dims[0], kernel, groups),
                                   Conv1d(down_dims[0], action_dim, 1))
        self.downsample_factor = 2 ** (len(down_dims) - 1)

    def blocks(self):
        """The conditional residual blocks, in the order denoise() applies them."""
        for stage in (*self.down, self.mid, *self.up):
            yield from (m for m in stage if isinstance(m, ConditionalResidualBlock1D))

    def films(self, step_emb, global_cond):
        """The modulation of every block, a flat list [scale_1, bias_1, scale_2, ...].

        step_emb (..., D_step) and global_cond (..., Dg) broadcast: (B, .) with (B, .) in training,
        (K, 1, .) with (1, B, .) to precompute K inference timesteps for B observations.
        """
        return [term for block in self.blocks() for term in block.film_terms(step_emb, global_cond)]

    def forward(self, x, timestep, global_cond):
        return self.denoise(x, self.films(self.step_embed(timestep.expand(x.shape[0])), global_cond))

    def denoise(self, x, modulation: list[torch.Tensor]):
        """x (B, T, Da) with the films() of its timestep and condition -> predicted noise (B, T, Da)."""
        if x.shape[1] % self.downsample_factor:
            raise ValueError(f"horizon {x.shape[1]} is not divisible by {self.downsample_factor}")
        films = iter(modulation)
        x = x.transpose(1, 2)  # (B, Da, T)
        skips = []
        for res1, res2, down in self.down:
            x = res1(x, next(films), next(films))
            x = res2(x, next(films), next(films))
            skips.append(x)
            x = down(x)
        for block in self.mid:
            x = block(x, next(films), next(films))
        for res1, res2, up in self.up:
            x = torch.cat((x, skips.pop()), dim=1)
            x = res1(x, next(films), next(films))
            x = up(res2(x, next(films), next(films)))
        return self.final(x).transpose(1, 2)
