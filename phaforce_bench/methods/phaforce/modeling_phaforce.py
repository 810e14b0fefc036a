"""PhaForce: CAP -> (p_t^c, p_t); the dual-gated Slow planner; the phase-routed Fast corrector.

Training order (three stages of the shared loop, phaforce_bench.core.training):
  1. "cap":  CAP alone on L_CAP (Eq. cap_loss) with the anticipation labels y_t^c, y_t^phase.
  2. "slow": the Slow planner (its visual and force encoders, the fusion, the diffusion head) on the diffusion
             loss, conditioned on CAP's *detached* predictions of each observation frame (CAP is frozen), so
             the gates see in training what they see at test time, not the ground-truth labels.
  3. "fast": Fast on L_fast (Eq. fast_loss) with CAP's detached (p_t^c, p_t) in the route and the teacher
             mix alike; h_t^slow is the demonstration's own commanded actions (Slow imitates them).
Without Fast (w/o Fast) the third stage is absent; stages 1-2 are seeded by their index, so they are the
same networks as the full method's.

At test time the executor calls plan() at f_s (CAP is recomputed on the planner's frames) and correct() at
f_c: CAP on the current frame, then Fast's c_t routed to delta_xi_t, integrated and composed by the executor
(T_t = T_slow o Delta T_fast). The phase belief used (uniform for w/o PB) is what correct() reports. The pose that
correct() is handed, and keeps as h_t^slow, is the slow pose with Fast's standing offset (T_slow o Delta T_{t-1}):
the command as the demonstrations' h_t^slow was, executed. With the bare slow pose, the plan-to-TCP gap (in
contact, the compression F / K, which Fast learns to read) would grow with Fast's own offset, and a wiping corrector
that reads the force there would withdraw past its target (see docs/methods/phaforce.md).
"""

import numpy as np
import torch

from phaforce_bench.core.data import shift_heights
from phaforce_bench.lib.geometry import action8_to_action10
from phaforce_bench.core.nn.diffusion import DiffusionHead
from phaforce_bench.core.nn.force import ForceEncoder
from phaforce_bench.core.nn.normalizer import planner_normalizer
from phaforce_bench.core.nn.vision import make_visual_encoder
from phaforce_bench.methods.phaforce.cap import ContactAwarePhasePredictor, cap_loss
from phaforce_bench.methods.phaforce.configuration_phaforce import (PhaForceConfig, PhaForceWoFastConfig, PhaForceWoORIConfig,
                                                            PhaForceWoPBConfig)
from phaforce_bench.methods.phaforce.corrector import FastCorrector, fast_loss, mixed_teacher, route, slow_history_features
from phaforce_bench.methods.phaforce.fusion import DualGatedFusion
from phaforce_bench.core.policy.base import Chunk, FastOutput, Policy, TrainStage
from phaforce_bench.core.policy.tensors import env_actions, obs_tensors, to_numpy

SLOW_MODULES = ("visual_encoder", "visual_proj", "force_encoder", "fusion", "head")


class PhaForcePolicy(Policy):
    name = "phaforce"
    label = "PhaForce"
    table_order = 70  # last, after its variants (the paper's ablation table)
    tables = ("main", "wiping", "ablation")
    config_class = PhaForceConfig
    has_corrector = True  # CAP runs at f_c in every variant (it schedules Fast and is recorded); Fast when use_fast
    residual_corrector = True  # Fast's delta_xi_t
    dataset_fields = ("label_targets", "teacher_targets", "action_history")

    def __init__(self, config, shapes, task=None):
        super().__init__(config, shapes, task)
        if task is None:
            raise ValueError(f"{self.name} needs the task declaration (its phases K, subspaces B_k and teachers)")
        c = config
        k = task.num_phases
        proprio_dim = shapes["proprio"][0]
        state_dim = shapes["object_state"][0] if c.obs_mode == "state" else None
        # Built in this order (CAP, Slow, Fast) so that CAP and Slow start from the same weights with or without Fast.
        self.cap = ContactAwarePhasePredictor(k, proprio_dim, state_dim, c.cameras if c.obs_mode == "image" else (),
                                              c.cap_hidden, c.force_hidden, c.d_force, c.cap_vision_width)
        self.views, self.visual_encoder, self.visual_proj = make_visual_encoder(c.obs_mode, c.cameras, state_dim,
                                                                                c.d_model)
        self.force_encoder = ForceEncoder(d_token=c.d_model, d_pooled=c.d_force, hidden=c.force_hidden)  # F_t tokens
        self.fusion = DualGatedFusion(c.d_model, c.num_heads, k, orthogonal=c.fusion == "ori")
        self.head = DiffusionHead(c.action_dim, c.horizon, (c.d_model + proprio_dim) * c.n_obs_steps,
                                  tuple(c.unet_down_dims), c.diffusion_train_steps, c.diffusion_inference_steps)
        self.fast = FastCorrector(proprio_dim, 4 * c.action_history, k, c.fast_hidden, c.fast_force_hidden,
                                  c.d_force) if c.use_fast else None
        self.register_buffer("subspace_masks", torch.as_tensor(task.subspace_masks(), dtype=torch.float32),
                             persistent=False)  # m_k (K, 6): B_k = diag(m_k)
        self.normalizer = planner_normalizer(c.action_dim, proprio_dim, state_dim)
        self.reset()

    @classmethod
    def dataset_options(cls, config):
        return {"fields": cls.dataset_fields, "contact_future_window": config.contact_future_window,
                "phase_offset": config.phase_offset, "action_history": config.action_history}

    def training_stages(self):
        c = self.config
        stages = [TrainStage("cap", ("cap",), {"train_steps": c.cap_train_steps, "keep_checkpoints": ()}),
                  TrainStage("slow", SLOW_MODULES)]
        if c.use_fast:
            stages.append(TrainStage("fast", ("fast",), {"train_steps": c.fast_train_steps, "keep_checkpoints": ()}))
        return tuple(stages)

    def reset(self):
        self._slow_history = []  # h_t^slow: the last action_history slow actions (10-D), at f_c

    # ------------------------------------------------------------ CAP
    def _frames(self, obs):
        """Normalised per-frame inputs of (B, n, ...) obs, flattened to (B*n, ...): (visual, wrench_hist, proprio)."""
        if self.views:
            visual = {v: obs[f"{v}_image"].flatten(0, 1) for v in self.views}
        else:
            visual = self.normalizer.normalize("object_state", obs["object_state"].flatten(0, 1))
        wrench = self.normalizer.normalize("wrench", obs["wrench_hist"].flatten(0, 1))
        proprio = self.normalizer.normalize("proprio", obs["proprio"].flatten(0, 1))
        return visual, wrench, proprio

    def phase_belief(self, phase_logits):
        """p_t = softmax(l^phi), or the uniform 1/K of the w/o PB ablation (training and test alike)."""
        if self.config.phase_belief == "uniform":
            return torch.full_like(phase_logits, 1.0 / phase_logits.shape[-1])
        return torch.softmax(phase_logits, dim=-1)

    def contact_and_phase(self, visual, wrench, proprio):
        """CAP's detached outputs for normalised frames: (p_t^c (B,), p_t (B, K))."""
        with torch.no_grad():
            contact_logit, phase_logits = self.cap(visual, wrench, proprio)
        return torch.sigmoid(contact_logit), self.phase_belief(phase_logits)

    # ------------------------------------------------------------ Slow
    def encode_obs(self, obs):
        """obs: dict of (B, n_obs, ...) tensors -> z_t = cond(v'_t, s_t) over the frames (B, n_obs * (d + P))."""
        b = obs["proprio"].shape[0]
        visual, wrench, proprio = self._frames(obs)
        contact_prob, belief = self.contact_and_phase(visual, wrench, proprio)
        v = self.visual_proj(self.visual_encoder(visual))  # v_t (B*n, d)
        force_tokens = self.force_encoder(wrench)[0]  # F_t (B*n, H_w, d)
        fused = self.fusion(v, force_tokens, belief, contact_prob[:, None])  # v'_t (Delta_t w/o ORI)
        return torch.cat((fused, proprio), dim=-1).reshape(b, -1)

    # ------------------------------------------------------------ Fast
    def channel_residual(self, wrench, proprio, proprio_raw, action_history, contact_prob, belief):
        """c_t (B, 6) from the current frame's normalised wrench / proprio, raw proprio and h_t^slow (B, n_hist, 10)."""
        width = self.normalizer.normalize("action", action_history)[..., -1:]
        history = slow_history_features(action_history, width, proprio_raw)
        return self.fast(wrench, proprio, history, contact_prob, belief)

    # ------------------------------------------------------------ training
    def stage_loss(self, stage, batch):
        obs = batch["obs"]
        if stage == "cap":
            current = {k: v[:, -1:] for k, v in obs.items()}  # the frame at t
            if self.config.cap_height_jitter:
                current = {k: v.clone() for k, v in current.items()}
                offset = (torch.rand(current["proprio"].shape[0]) * 2 - 1) * self.config.cap_height_jitter  # (B,)
                shift_heights(current, offset, self.task.object_height_dims if self.task is not None else ())
            visual, wrench, proprio = self._frames(current)
            contact_logit, phase_logits = self.cap(visual, wrench, proprio)
            loss, bce, ce = cap_loss(contact_logit, phase_logits, batch["contact_target"], batch["phase_target"],
                                     self.config.phase_loss_weight)
            return loss, {"contact_bce": float(bce.detach()), "phase_ce": float(ce.detach())}
        if stage == "slow":
            actions = self.normalizer.normalize("action", batch["action"])  # (B, H_a, 10)
            loss = self.head.loss(actions, self.encode_obs(obs))
            return loss, {"diffusion_loss": float(loss.detach())}
        if stage == "fast":
            current = {k: v[:, -1:] for k, v in obs.items()}
            visual, wrench, proprio = self._frames(current)
            contact_prob, belief = self.contact_and_phase(visual, wrench, proprio)
            c = self.channel_residual(wrench, proprio, current["proprio"][:, 0], batch["action_history"],
                                      contact_prob, belief)
            delta_xi = route(c, belief, contact_prob, self.subspace_masks)  # Eq. fast_delta_xi
            target = mixed_teacher(batch["teacher_targets"], belief, contact_prob)  # Eq. fast_teacher_mix
            loss = fast_loss(delta_xi, target)
            return loss, {"fast_l1": float(loss.detach())}
        raise ValueError(f"{self.name}: unknown training stage {stage!r}")

    # ------------------------------------------------------------ inference
    @torch.no_grad()
    def plan(self, obs_seq, generator=None):
        """obs_seq: dict of (n_obs, ...) numpy arrays -> Chunk of H_a absolute env actions (H_a, 8)."""
        cond = self.encode_obs(obs_tensors(obs_seq, self.device))
        return Chunk(env_actions(self.normalizer.unnormalize("action", self.head.sample(cond, generator=generator))[0]))

    @torch.no_grad()
    def correct(self, obs, slow_action, chunk_index, chunk):
        """CAP and Fast at f_c on the current frame (obs: (1, ...) arrays) -> FastOutput(delta_xi_t, p_t^c, p_t)."""
        current = obs_tensors(obs, self.device)
        visual, wrench, proprio = self._frames(current)
        contact_prob, belief = self.contact_and_phase(visual, wrench, proprio)
        out = FastOutput(contact_prob=float(contact_prob[0]), phase_belief=to_numpy(belief[0]))
        if self.fast is None:
            return out
        step = action8_to_action10(np.asarray(slow_action, dtype=np.float64)[None])[0]
        self._slow_history = (self._slow_history or [step] * self.config.action_history)[1:] + [step]
        history = torch.as_tensor(np.stack(self._slow_history), dtype=torch.float32, device=self.device)[None]
        c = self.channel_residual(wrench, proprio, current["proprio"][:, 0], history, contact_prob, belief)
        out.delta_xi = to_numpy(route(c, belief, contact_prob, self.subspace_masks)[0])  # delta_xi_t
        out.extras["channel_residual"] = to_numpy(c[0])  # c_t
        return out


class PhaForceWoPB(PhaForcePolicy):
    """w/o PB: p_t replaced by the uniform 1/K in training and at test (the gates, the route, the teacher mix)."""

    name = "phaforce_wo_pb"
    label = "PhaForce (w/o PB)"
    table_order = 40
    tables = ("ablation",)
    config_class = PhaForceWoPBConfig


class PhaForceWoORI(PhaForcePolicy):
    """w/o ORI: the cross-attention output Delta_t replaces the fused token v'_t as the diffusion condition."""

    name = "phaforce_wo_ori"
    label = "PhaForce (w/o ORI)"
    table_order = 50
    tables = ("ablation",)
    config_class = PhaForceWoORIConfig


class PhaForceWoFast(PhaForcePolicy):
    """w/o Fast: no Fast corrector; CAP still runs at f_c (it gates Slow and is recorded)."""

    name = "phaforce_wo_fast"
    label = "PhaForce (w/o Fast)"
    table_order = 60
    tables = ("wiping", "ablation")  # the paper's wiping tables list w/o Fast too
    config_class = PhaForceWoFastConfig
    residual_corrector = False
    derived_from = PhaForcePolicy.name  # its two stages are PhaForce's, bit for bit: see without_fast


def without_fast(policy):
    """The w/o Fast variant of a trained PhaForce: its CAP and Slow networks, no corrector.

    Training phaforce_wo_fast runs PhaForce's first two stages, seeded by their index, on the same data: it
    reproduces these networks bit for bit (tests/test_phaforce.py), so a trained PhaForce gives its w/o Fast
    ablation without a second training run."""
    if policy.config.use_fast is False or policy.name != PhaForcePolicy.name:
        raise ValueError(f"without_fast needs a trained {PhaForcePolicy.name!r} policy, got {policy.name!r}")
    return PhaForceWoFast.derive(policy)
