"""The diffusion action head: epsilon-prediction DDPM training, DDIM sampling (paper: 100 / 10 steps).

Schedulers come from diffusers (a well-tested implementation of the DDIM update and the squared-cosine
beta schedule); the noise-prediction network is phaforce_bench.nn.unet1d.ConditionalUnet1D.
Actions are denoised in the normalised real action space: (xyz, 6D rotation, width) = 10-D.
"""

import torch
from diffusers import DDIMScheduler
from torch import nn
from torch.nn import functional as F

from phaforce_bench.nn.unet1d import ConditionalUnet1D

TRAIN_STEPS = 100  # DDIM / DDPM training timesteps
INFERENCE_STEPS = 10  # DDIM inference steps


def make_scheduler(train_steps=TRAIN_STEPS):
    return DDIMScheduler(num_train_timesteps=train_steps, beta_schedule="squaredcos_cap_v2",
                         prediction_type="epsilon", clip_sample=True, set_alpha_to_one=True, steps_offset=0)


class DiffusionHead(nn.Module):
    """p(a_{t:t+H_a-1} | cond).  loss(actions (B, H, Da), cond (B, Dg)) -> scalar; sample(cond (B, Dg)) -> (B, H, Da)."""

    def __init__(self, action_dim, horizon, cond_dim, down_dims=(256, 512, 1024), train_steps=TRAIN_STEPS,
                 inference_steps=INFERENCE_STEPS):
        super().__init__()
        self.action_dim, self.horizon, self.inference_steps = action_dim, horizon, inference_steps
        self.net = ConditionalUnet1D(action_dim, cond_dim, down_dims=down_dims)
        self.scheduler = make_scheduler(train_steps)

    def loss(self, actions, cond):
        noise = torch.randn_like(actions)
        t = torch.randint(0, self.scheduler.config.num_train_timesteps, (actions.shape[0],), device=actions.device)
        noisy = self.scheduler.add_noise(actions, noise, t)
        return F.mse_loss(self.net(noisy, t, cond), noise)

    @torch.no_grad()
    def sample(self, cond, generator=None):
        x = torch.randn((cond.shape[0], self.horizon, self.action_dim), generator=generator, device=cond.device)
        self.scheduler.set_timesteps(self.inference_steps)
        for t in self.scheduler.timesteps:
            eps = self.net(x, t.reshape(1).to(cond.device), cond)
            x = self.scheduler.step(eps, t, x, generator=generator).prev_sample
        return x
