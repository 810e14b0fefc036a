"""Diffusion Policy: observation encoder -> global condition -> diffusion action head.

Condition per observation frame: the visual token v_t (d; three ResNet-18 views in image mode, an MLP
over the perceived object state in state mode) and proprioception s_t (10); DP (force-concat) adds the
TCN's pooled force embedding f_t^emb (d_f). The n_obs frames are concatenated into the global
condition of the U-Net (Diffusion Policy's design). Actions are denoised in the normalised 10-D real
action space and converted to the env's 8-D absolute action.
"""

import torch

from phaforce_bench.core.nn.diffusion import DiffusionHead
from phaforce_bench.core.nn.force import ForceEncoder
from phaforce_bench.core.nn.gripper import GripperLevelHead
from phaforce_bench.core.nn.normalizer import planner_normalizer
from phaforce_bench.core.nn.vision import make_visual_encoder
from phaforce_bench.core.policy.base import Chunk, Policy
from phaforce_bench.core.policy.tensors import env_actions, obs_tensors, to_numpy
from baselines.dp.configuration_dp import DPConfig


class DiffusionPolicy(Policy):
    name = "dp"
    label = "DP"
    table_order = 10  # the paper's row order, 10 apart: DP, DP (force-concat), RDP, the 3 variants, PhaForce
    config_class = DPConfig

    def __init__(self, config, shapes, task=None):
        super().__init__(config, shapes, task)
        c = config
        state_dim = shapes["object_state"][0] if c.obs_mode == "state" else None
        self.views, self.visual_encoder, self.visual_proj = make_visual_encoder(c.obs_mode, c.cameras, state_dim,
                                                                                c.d_model)
        # Only the pooled embedding is used here; the per-step tokens are for PhaForce's cross-attention.
        self.force_encoder = ForceEncoder(d_token=c.force_hidden, d_pooled=c.d_force, hidden=c.force_hidden) if c.use_force else None
        proprio_dim = shapes["proprio"][0]  # 10, or 9 when the planner does not see the gripper
        per_step = c.d_model + proprio_dim + (c.d_force if c.use_force else 0)
        steps, dim = self.denoised_shape()
        self.head = DiffusionHead(dim, steps, per_step * c.n_obs_steps, tuple(c.unet_down_dims),
                                  c.diffusion_train_steps, c.diffusion_inference_steps)
        self.gripper_head = None
        if c.gripper_head:
            if task is None or not task.gripper_levels:
                raise ValueError("gripper_head=True needs the task's gripper levels (TaskSpec.gripper_levels)")
            self.gripper_head = GripperLevelHead(per_step * c.n_obs_steps, c.horizon, task.gripper_levels)
        self.normalizer = planner_normalizer(c.action_dim, proprio_dim, state_dim)

    def denoised_shape(self):
        """(steps, channels) of what the diffusion head denoises: DP's action chunk (H_a, 10); RDP's latent chunk."""
        return self.config.horizon, self.config.action_dim

    # ------------------------------------------------------------ encoding
    def encode_obs(self, obs):
        """obs: dict of (B, n_obs, ...) tensors -> global condition (B, n_obs * per_step)."""
        b, n = obs["proprio"].shape[:2]
        feats = []
        if self.views:
            images = {v: obs[f"{v}_image"].flatten(0, 1) for v in self.views}  # (B*n, H, W, 3)
            feats.append(self.visual_proj(self.visual_encoder(images)))
        else:
            state = self.normalizer.normalize("object_state", obs["object_state"].flatten(0, 1))
            feats.append(self.visual_encoder(state))  # v_t: (B*n, d)
        feats.append(self.normalizer.normalize("proprio", obs["proprio"].flatten(0, 1)))  # s_t: (B*n, 10 or 9)
        if self.force_encoder is not None:
            wrench = self.normalizer.normalize("wrench", obs["wrench_hist"].flatten(0, 1))  # (B*n, H_w, 6)
            feats.append(self.force_encoder(wrench)[1])  # f_t^emb: (B*n, d_f)
        return torch.cat(feats, dim=-1).reshape(b, -1)

    # ------------------------------------------------------------ training
    def loss(self, batch):
        cond = self.encode_obs(batch["obs"])
        actions = self.normalizer.normalize("action", batch["action"])  # (B, H_a, 10)
        loss = self.head.loss(actions, cond)
        logs = {"diffusion_loss": float(loss.detach())}
        if self.gripper_head is not None:
            gripper_loss = self.gripper_head.loss(cond, batch["action"][..., -1])
            loss = loss + gripper_loss
            logs["gripper_loss"] = float(gripper_loss.detach())
        return loss, logs

    # ------------------------------------------------------------ inference
    @torch.no_grad()
    def plan(self, obs_seq, generator=None):
        """obs_seq: dict of (n_obs, ...) numpy arrays -> Chunk of H_a absolute env actions (H_a, 8)."""
        cond = self.encode_obs(obs_tensors(obs_seq, self.device))
        actions = env_actions(self.normalizer.unnormalize("action", self.head.sample(cond, generator=generator))[0])
        if self.gripper_head is not None:  # the gripper level from its classifier, not the diffusion's width
            actions[:, 7] = to_numpy(self.gripper_head.widths(cond)[0])
        return Chunk(actions)
