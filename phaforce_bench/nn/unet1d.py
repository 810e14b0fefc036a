"""The noise-prediction network: a 1-D conditional U-Net with FiLM conditioning (Diffusion Policy design).

Residual Conv1d blocks (GroupNorm, Mish); every block is modulated by the global condition (the
diffusion step embedding concatenated with the observation features) through FiLM scale and bias.
"""

import math

import torch
from torch import nn


class SinusoidalPosEmb(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.dim = dim

    def forward(self, t):  # t: (B,) -> (B, dim)
        half = self.dim // 2
        freqs = torch.exp(-math.log(10000) * torch.arange(half, device=t.device) / (half - 1))
        args = t.float()[:, None] * freqs[None]
        return torch.cat((args.sin(), args.cos()), dim=-1)


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish.  x: (B, C_in, T) -> (B, C_out, T)."""

    def __init__(self, c_in, c_out, kernel, groups=8):
        super().__init__()
        self.block = nn.Sequential(nn.Conv1d(c_in, c_out, kernel, padding=kernel // 2), nn.GroupNorm(groups, c_out),
                                   nn.Mish())

    def forward(self, x):
        return self.block(x)


class ConditionalResidualBlock1D(nn.Module):
    """Two Conv1dBlocks with FiLM from the condition between them.  x: (B, C_in, T), cond: (B, D) -> (B, C_out, T)."""

    def __init__(self, c_in, c_out, cond_dim, kernel=5, groups=8):
        super().__init__()
        self.blocks = nn.ModuleList([Conv1dBlock(c_in, c_out, kernel, groups), Conv1dBlock(c_out, c_out, kernel, groups)])
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out))  # per-channel scale and bias
        self.residual = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()
        self.c_out = c_out

    def forward(self, x, cond):
        out = self.blocks[0](x)
        scale, bias = self.film(cond).unsqueeze(-1).chunk(2, dim=1)
        out = self.blocks[1](scale * out + bias)
        return out + self.residual(x)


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
                                   nn.Conv1d(down_dims[0], action_dim, 1))
        self.downsample_factor = 2 ** (len(down_dims) - 1)

    def forward(self, x, timestep, global_cond):
        if x.shape[1] % self.downsample_factor:
            raise ValueError(f"horizon {x.shape[1]} is not divisible by {self.downsample_factor}")
        x = x.transpose(1, 2)  # (B, Da, T)
        cond = torch.cat((self.step_embed(timestep.expand(x.shape[0])), global_cond), dim=-1)
        skips = []
        for res1, res2, down in self.down:
            x = res2(res1(x, cond), cond)
            skips.append(x)
            x = down(x)
        for block in self.mid:
            x = block(x, cond)
        for res1, res2, up in self.up:
            x = torch.cat((x, skips.pop()), dim=1)
            x = up(res2(res1(x, cond), cond))
        return self.final(x).transpose(1, 2)
