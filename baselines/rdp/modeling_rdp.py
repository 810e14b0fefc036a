"""Reactive Diffusion Policy (Xue et al. 2025), adapted to the paper's shared settings (f_s 6 Hz, f_c 24 Hz, H_a 16).

Slow: Diffusion Policy's planner (the same observation encoder and condition: vision or state + proprio, no force)
denoises a *latent* chunk (H_a / 4 steps x C) of the Asymmetric Tokenizer instead of the actions, in the space of
a latent normaliser fitted by encoding the training set. Its Chunk carries the latent as payload.
Fast: at every control step the tokenizer's GRU decoder re-decodes the executing chunk's latent with the wrench
measured since the chunk was planned (w_0..w_i, the last i + 1 samples of the wrench history) and the executor
runs its step-i output. RDP has no phase schedule: it is phase-agnostic by design.

Training: stage "tokenizer" (the tokenizer on the recorded chunks and their wrenches, L1 + KL), then stage
"latent" (the planner, tokenizer frozen at its EMA weights; the latent normaliser is fitted when the stage
begins). Diffusion targets are the posterior means of the encoded chunks (the reference samples the posterior;
with KL weight 1e-6 its variance is negligible and the mean keeps the targets deterministic).
"""

import torch

from baselines.dp.modeling_dp import DiffusionPolicy
from baselines.rdp.configuration_rdp import RDPConfig
from baselines.rdp.tokenizer import AsymmetricTokenizer
from phaforce_bench.core.nn.normalizer import Normalizer
from phaforce_bench.core.policy.base import Chunk, FastOutput, TrainStage
from phaforce_bench.core.policy.tensors import env_actions, obs_tensors

ENCODE_BATCH = 512  # chunks per forward pass when the latent normaliser encodes the dataset


class ReactiveDiffusionPolicy(DiffusionPolicy):
    name = "rdp"
    label = "RDP"
    table_order = 30
    config_class = RDPConfig
    has_corrector = True  # the fast decoder, at f_c
    dataset_fields = ("wrench_future",)  # the wrench at each step of the chunk, the decoder's input

    def __init__(self, config, shapes, task=None):
        super().__init__(config, shapes, task)
        c = config
        self.tokenizer = AsymmetricTokenizer(c.action_dim, c.horizon, c.latent_dim, c.tokenizer_hidden,
                                             c.decoder_hidden)
        self.latent_normalizer = Normalizer({"latent": ("minmax", c.latent_dim)})

    def denoised_shape(self):
        return self.config.latent_steps, self.config.latent_dim

    def training_stages(self):
        return (TrainStage("tokenizer", ("tokenizer",), {"train_steps": self.config.tokenizer_train_steps,
                                                         "keep_checkpoints": ()}),
                TrainStage("latent", ("visual_encoder", "visual_proj", "head")))

    # ------------------------------------------------------------ tokenizer
    def _wrench(self, wrench):
        return self.normalizer.normalize("wrench", wrench)

    def encode_chunk(self, actions):
        """Real (B, H_a, 10) chunks -> the posterior means of their latents (B, H_a / 4, C)."""
        return self.tokenizer.encode(self.normalizer.normalize("action", actions))[0]

    def decode_chunk(self, latent, wrench):
        """latent (B, H_a / 4, C) unnormalised, wrench (B, T, 6) in newtons -> real actions (B, T, 10)."""
        return self.normalizer.unnormalize("action", self.tokenizer.decode(latent, self._wrench(wrench)))

    @torch.no_grad()
    def begin_stage(self, stage, train_data):
        if stage != "latent":
            return
        loader = torch.utils.data.DataLoader(train_data, batch_size=ENCODE_BATCH, shuffle=False)
        means = [self.encode_chunk(batch["action"]) for batch in loader]
        self.latent_normalizer.fit({"latent": torch.cat(means).flatten(0, 1).numpy()})

    # ------------------------------------------------------------ training
    def stage_loss(self, stage, batch):
        if stage == "tokenizer":
            actions = self.normalizer.normalize("action", batch["action"])
            loss, recon, kl = self.tokenizer.loss(actions, self._wrench(batch["wrench_future"]), self.config.kl_weight)
            return loss, {"recon_l1": float(recon.detach()), "kl": float(kl.detach())}
        if stage == "latent":
            with torch.no_grad():
                target = self.latent_normalizer.normalize("latent", self.encode_chunk(batch["action"]))
            loss = self.head.loss(target, self.encode_obs(batch["obs"]))
            return loss, {"diffusion_loss": float(loss.detach())}
        raise ValueError(f"{self.name}: unknown training stage {stage!r}")

    def loss(self, batch):
        raise ValueError(f"{self.name} trains in stages {[s.name for s in self.training_stages()]}: use stage_loss")

    # ------------------------------------------------------------ inference
    @torch.no_grad()
    def plan(self, obs_seq, generator=None):
        """The latent chunk at f_s; its actions are decoded with the wrench of now held over the chunk (what the
        decoder would run without new force), the latent rides along as the payload for correct()."""
        obs = obs_tensors(obs_seq, self.device)
        latent = self.latent_normalizer.unnormalize("latent", self.head.sample(self.encode_obs(obs), generator=generator))
        now = obs["wrench_hist"][:, -1, -1:].expand(-1, self.config.horizon, -1)
        return Chunk(env_actions(self.decode_chunk(latent, now)[0]), payload=latent)

    @torch.no_grad()
    def correct(self, obs, slow_action, chunk_index, chunk):
        """Step `chunk_index` of the executing chunk, decoded from its latent and the wrench w_0..w_i measured
        since it was planned; before the first chunk (index -1) the executor's hold pose stands."""
        if chunk is None or chunk_index < 0 or chunk.payload is None:
            return FastOutput()
        wrench = obs_tensors(obs, self.device)["wrench_hist"][:, 0, -(chunk_index + 1):]  # (1, i + 1, 6): chunk steps 0..i
        action = self.decode_chunk(chunk.payload, wrench)[:, -1]
        return FastOutput(action=env_actions(action)[0])
