"""The diffusion action head: epsilon-prediction DDPM training, DDIM sampling (paper: 100 / 10 steps).

Schedulers come from diffusers (a well-tested implementation of the DDIM update and the squared-cosine
beta schedule); the noise-prediction network is phaforce_bench.core.nn.unet1d.ConditionalUnet1D.
Actions are denoised in the normalised real action space: (xyz, 6D rotation, width) = 10-D.
"""

import torch
from diffusers import DDIMScheduler
from torch import nn
from torch.nn import functional as F

from phaforce_bench.core.nn.tracing import FrozenInference, trace
from phaforce_bench.core.nn.unet1d import ConditionalUnet1D

TRAIN_STEPS = 100  # DDIM / DDPM training timesteps
INFERENCE_STEPS = 10  # DDIM inference steps


def make_scheduler(train_steps=TRAIN_STEPS):
    return DDIMScheduler(num_train_timesteps=train_steps, beta_schedule="squaredcos_cap_v2",
                         prediction_type="epsilon", clip_sample=True, set_alpha_to_one=True, steps_offset=0)


class DiffusionHead(FrozenInference, nn.Module):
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

    def optimize_for_inference(self, enabled=True):
        """Sample through a frozen TorchScript copy of the DDIM loop in eval mode.

        At batch 1 on a CPU a denoising step is a few hundred small ops whose dispatch overhead rivals
        their arithmetic, and diffusers' step() adds Python around each of the 10 steps; the frozen
        loop cuts both (docs/performance.md) and gives the eager numbers (a test holds it to the diffusers
        loop). One step is traced and the loop around it scripted: tracing the unrolled loop would take
        several times longer. Training always uses the eager network.
        """
        return super().optimize_for_inference(enabled)

    @torch.no_grad()
    def sample(self, cond, generator=None):
        x = torch.randn((cond.shape[0], self.horizon, self.action_dim), generator=generator, device=cond.device)
        self.scheduler.set_timesteps(self.inference_steps)
        if self.use_frozen():
            return self.frozen(self._build_sampler, x, cond, key=self.inference_steps)(x, cond)
        timesteps = self.scheduler.timesteps
        # FiLM modulations of all K steps at once: each entry (K, B, C, 1).
        films = self.net.films(self.net.step_embed(timesteps.to(cond.device))[:, None], cond[None])
        for k, t in enumerate(timesteps):
            eps = self.net.denoise(x, [f[k] for f in films])
            x = self.scheduler.step(eps, t, x, generator=generator).prev_sample
        return x

    def _build_sampler(self, inputs):
        x, cond = inputs
        timesteps = self.scheduler.timesteps.to(cond.device)
        coeffs = ddim_coefficients(self.scheduler).to(cond.device)
        films = trace(_Films(self.net), (timesteps, cond))
        step = trace(_DDIMStep(self.net, self.scheduler), (x, [f[0] for f in films(timesteps, cond)], coeffs[0]))
        return torch.jit.script(_DDIMLoop(films, step, timesteps, coeffs).eval())


def ddim_coefficients(scheduler):
    """(K, 4): sqrt(1 - abar_t), sqrt(abar_t), sqrt(abar_prev), sqrt(1 - abar_prev) of each inference
    step, for the scheduler's current set_timesteps().

    diffusers' DDIMScheduler.step (eta = 0) written out with the scheduler's own tables; tests hold the
    traced update to step().
    """
    cfg = scheduler.config
    stride = cfg.num_train_timesteps // scheduler.num_inference_steps
    alphas = scheduler.alphas_cumprod
    rows = []
    for t in scheduler.timesteps.tolist():
        a = float(alphas[t])
        a_prev = float(alphas[t - stride]) if t - stride >= 0 else float(scheduler.final_alpha_cumprod)
        rows.append(((1 - a) ** 0.5, a ** 0.5, a_prev ** 0.5, (1 - a_prev) ** 0.5))
    return torch.tensor(rows, dtype=torch.float32)


class _Films(nn.Module):
    """ConditionalUnet1D.films of K timesteps for a condition: (timesteps (K,), cond (B, Dg)) -> list."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, timesteps, cond):
        return self.net.films(self.net.step_embed(timesteps)[:, None], cond[None])


class _DDIMStep(nn.Module):
    """One denoising step and its DDIM update (eta = 0, epsilon prediction): the traced unit."""

    def __init__(self, net, scheduler):
        super().__init__()
        cfg = scheduler.config
        if cfg.prediction_type != "epsilon" or cfg.thresholding:
            raise ValueError(f"the traced sampler supports epsilon prediction without thresholding, got {dict(cfg)}")
        self.net = net
        self.clip = float(cfg.clip_sample_range) if cfg.clip_sample else None

    def forward(self, x, modulation: list[torch.Tensor], coeffs):
        eps = self.net.denoise(x, modulation)
        x0 = (x - coeffs[0] * eps) / coeffs[1]  # predicted x_0
        if self.clip is not None:
            x0 = x0.clamp(-self.clip, self.clip)
        return coeffs[2] * x0 + coeffs[3] * eps


class _DDIMLoop(nn.Module):
    """The K-step sampling loop around the traced FiLM precomputation and DDIM step (scripted)."""

    def __init__(self, films, step, timesteps, coeffs):
        super().__init__()
        self.films, self.step = films, step
        self.timesteps, self.coeffs = timesteps, coeffs

    def forward(self, x, cond):
        films = self.films(self.timesteps, cond)
        for k in range(self.coeffs.shape[0]):
            modulation: list[torch.Tensor] = [f[k] for f in films]
            x = self.step(x, modulation, self.coeffs[k])
        return x
