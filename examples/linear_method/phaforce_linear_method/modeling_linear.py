"""Linear: one linear map from the last n_obs_steps observations to the whole action chunk (H_a, 10)."""

import torch
from torch import nn

from phaforce_bench.core.nn.normalizer import planner_normalizer
from phaforce_bench.core.policy import Chunk, Policy
from phaforce_bench.core.policy.tensors import env_actions, obs_tensors
from phaforce_linear_method.configuration_linear import LinearConfig


class LinearPolicy(Policy):
    name = "linear"  # the CLI name: the entry point's name
    config_class = LinearConfig
    label = "Linear (example)"  # its row label in the tables and the leaderboard
    # table_order None (the default): its rows come after the project's

    def __init__(self, config, shapes, task=None):
        super().__init__(config, shapes, task)
        if config.obs_mode != "state":
            raise ValueError(f"linear: obs_mode={config.obs_mode!r}; the linear map reads the perceived object state "
                             f"(obs_mode='state')")
        proprio_dim, state_dim = self.shapes["proprio"][0], self.shapes["object_state"][0]
        per_step = proprio_dim + state_dim + (6 if config.use_wrench else 0)
        # The statistics travel inside the saved policy (buffers): fit_normalizer fills them before training.
        self.normalizer = planner_normalizer(config.action_dim, proprio_dim, state_dim)
        self.net = nn.Linear(config.n_obs_steps * per_step, config.horizon * config.action_dim)

    def _features(self, obs):
        """obs: dict of (B, n_obs, ...) tensors -> (B, n_obs * per_step)."""
        feats = [self.normalizer.normalize("proprio", obs["proprio"]),  # s_t: (B, n_obs, 9 or 10)
                 self.normalizer.normalize("object_state", obs["object_state"])]  # (B, n_obs, D)
        if self.config.use_wrench:
            latest = obs["wrench_hist"][:, :, -1]  # the last F/T reading of each frame: (B, n_obs, 6)
            feats.append(self.normalizer.normalize("wrench", latest))
        return torch.cat(feats, dim=-1).flatten(1)

    def _predict(self, obs):
        """-> the normalised chunk (B, H_a, 10)."""
        x = self._features(obs)
        return self.net(x).reshape(len(x), self.config.horizon, self.config.action_dim)

    def loss(self, batch):
        target = self.normalizer.normalize("action", batch["action"])  # (B, H_a, 10)
        # Padded steps past a demonstration's end repeat its last action; they are trained on, as DP does.
        loss = nn.functional.mse_loss(self._predict(batch["obs"]), target)
        return loss, {"mse": float(loss.detach())}

    @torch.no_grad()
    def plan(self, obs_seq):
        """obs_seq: dict of (n_obs, ...) numpy arrays -> Chunk of H_a absolute env actions (H_a, 8)."""
        predicted = self._predict(obs_tensors(obs_seq, self.device))
        # Clipped to [-1, 1], the demonstrations' range under the min/max normaliser: an unfit map stays in the scene.
        chunk = self.normalizer.unnormalize("action", predicted.clamp(-1.0, 1.0))
        return Chunk(env_actions(chunk[0]))
