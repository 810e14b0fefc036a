"""Configuration of Reactive Diffusion Policy: DP's planner settings plus the Asymmetric Tokenizer's.

Sizes follow the public implementation's wiping/lifting configuration (a 32-channel convolutional encoder
with two stride-2 layers, a GRU decoder of hidden size 32, KL weight 1e-6), adapted to the paper's shared
chunk H_a = 16: the 16-step chunk becomes 4 latent steps of `latent_dim` channels (64 numbers for the
chunk's 160, the reference's 2.5x compression of 32 x 10 into 8 x 16).
"""

from dataclasses import dataclass
from typing import ClassVar

from baselines.dp.configuration_dp import DPConfig

TOKENIZER_STRIDE = 4  # two stride-2 convolutions: H_a steps -> H_a / 4 latent steps


@dataclass
class RDPConfig(DPConfig):
    method: str = "rdp"
    latent_dim: int = 16  # channels of each latent step (the reference's n_embed)
    tokenizer_hidden: int = 32  # encoder channels (the reference's conv_latent_dims)
    decoder_hidden: int = 32  # the GRU's hidden size (the reference's rnn_latent_dims)
    kl_weight: float = 1e-6  # small: a non-strict Gaussian regulariser of the latent (the reference's)
    tokenizer_train_steps: int = 20_000  # stage 1 (not published for the reference; the tokenizer is tiny)
    profiles: ClassVar[dict] = {
        **DPConfig.profiles,
        # 12000 tokenizer steps: held-out chunks decode to within a few mm and under a degree (docs/methods/rdp.md),
        # and the tokenizer stage stays small beside the latent stage's 6000 U-Net steps.
        "cpu": {**DPConfig.profiles["cpu"], "tokenizer_train_steps": 12000},
        "quick": {**DPConfig.profiles["quick"], "tokenizer_train_steps": 2000},
        "smoke": {**DPConfig.profiles["smoke"], "tokenizer_train_steps": 10},
    }

    def __post_init__(self):
        super().__post_init__()
        if self.use_force or self.gripper_head:
            raise ValueError("rdp: use_force and gripper_head are DP variants' switches; RDP's planner sees no force "
                             "(its decoder does) and decodes the gripper with the rest of the chunk")
        if self.horizon % TOKENIZER_STRIDE:
            raise ValueError(f"horizon H_a = {self.horizon}: RDP's tokenizer halves it twice, expected a multiple of "
                             f"{TOKENIZER_STRIDE}")
        if self.kl_weight < 0:
            raise ValueError(f"kl_weight = {self.kl_weight}: expected >= 0")

    @property
    def latent_steps(self):
        return self.horizon // TOKENIZER_STRIDE
