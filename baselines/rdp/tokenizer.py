"""RDP's Asymmetric Tokenizer (stage 1): an action chunk <-> a short latent sequence, decoded causally in force.

Encoder (the slow side, run on whole chunks): Conv1d(k5, s2) -> ReLU -> Conv1d(k5, s2) -> a 1x1 convolution to
the Gaussian moments (mean, log-variance) of each latent step: (B, H_a, 10) -> (B, H_a / 4, C) twice.

Decoder (the fast side, run at f_c): a single-layer GRU whose input at chunk step i is the whole flattened latent
concatenated with the normalised wrench w_i of that step, then a linear layer to the action a_i. A GRU is causal:
the action of step i depends on w_0..w_i only, so at run time step i is decoded from the wrench measured so far.

Loss (Eq. of the RDP paper): L1 reconstruction of the normalised chunk + kl_weight * KL(q(z|a) || N(0, I)).
"""

import torch
from torch import nn

from baselines.rdp.configuration_rdp import TOKENIZER_STRIDE

WRENCH_DIM = 6
LOGVAR_RANGE = (-30.0, 20.0)  # clamp as Stable Diffusion's DiagonalGaussianDistribution does


class AsymmetricTokenizer(nn.Module):
    def __init__(self, action_dim, horizon, latent_dim=16, hidden=32, decoder_hidden=32):
        super().__init__()
        if horizon % TOKENIZER_STRIDE:
            raise ValueError(f"horizon {horizon}: expected a multiple of {TOKENIZER_STRIDE}")
        self.action_dim, self.horizon, self.latent_dim = action_dim, horizon, latent_dim
        self.latent_steps = horizon // TOKENIZER_STRIDE
        self.encoder = nn.Sequential(nn.Conv1d(action_dim, hidden, 5, stride=2, padding=2), nn.ReLU(),
                                     nn.Conv1d(hidden, hidden, 5, stride=2, padding=2))
        self.moments = nn.Conv1d(hidden, 2 * latent_dim, 1)
        self.decoder = nn.GRU(self.latent_steps * latent_dim + WRENCH_DIM, decoder_hidden, batch_first=True)
        self.readout = nn.Linear(decoder_hidden, action_dim)

    def encode(self, actions):
        """actions (B, H_a, A) normalised -> (mean, logvar), each (B, H_a / 4, C)."""
        moments = self.moments(self.encoder(actions.transpose(1, 2))).transpose(1, 2)
        mean, logvar = moments.chunk(2, dim=-1)
        return mean, logvar.clamp(*LOGVAR_RANGE)

    def decode(self, latent, wrench):
        """latent (B, H_a / 4, C), wrench (B, T, 6) normalised, T <= H_a steps of the chunk -> actions (B, T, A)."""
        z = latent.flatten(1)[:, None].expand(-1, wrench.shape[1], -1)
        hidden, _ = self.decoder(torch.cat((z, wrench), dim=-1))
        return self.readout(hidden)

    def loss(self, actions, wrench, kl_weight):
        """(loss, L1 reconstruction, KL) of a batch of normalised chunks and their recorded wrenches (B, H_a, 6)."""
        mean, logvar = self.encode(actions)
        latent = mean + torch.exp(0.5 * logvar) * torch.randn_like(mean)  # reparameterised sample
        recon = (self.decode(latent, wrench) - actions).abs().mean()
        kl = 0.5 * (mean.pow(2) + logvar.exp() - 1.0 - logvar).sum(dim=(1, 2)).mean()
        return recon + kl_weight * kl, recon, kl
