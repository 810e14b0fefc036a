"""Gymnasium interface to the robosuite task environments."""

import gymnasium as gym
import numpy as np
import robosuite
from gymnasium import spaces

from robosuite_tasks.rizon4s import GRIPPER_WIDTH_RANGE

GYM_NAMESPACE = "phaforce_bench"


class ContactRichGymEnv(gym.Env):
    """A robosuite ContactRichEnv (or task subclass) behind the Gymnasium API.

    Observations are a Dict of the env's own keys (wrench, wrench_hist, tcp_pose, gripper_width,
    `<camera>_image`, plus task keys); the action is the env's 8-D absolute TCP pose + width.
    `terminated` is set on success or a simulation instability, `truncated` at the horizon.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 24}

    def __init__(self, env_name="ContactRichEnv", render_mode=None, **env_kwargs):
        if ":" in env_name:  # a "module:Class" reference (TaskSpec.env): importing it registers the class
            from phaforce_bench.registry import resolve

            env_name = resolve(env_name).__name__
        env_kwargs.setdefault("robots", "Rizon4s")
        self.env = robosuite.make(env_name, **env_kwargs)
        self.render_mode = render_mode
        obs = self.env.reset()
        self.observation_space = spaces.Dict({k: self._space_for(k, v) for k, v in self._filter(obs).items()})
        low = np.concatenate((np.full(7, -np.inf), [GRIPPER_WIDTH_RANGE[0]])).astype(np.float32)
        high = np.concatenate((np.full(7, np.inf), [GRIPPER_WIDTH_RANGE[1]])).astype(np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)

    @staticmethod
    def _filter(obs):
        # Drop robosuite's auto-concatenated modality vectors; keep the named signals.
        return {k: v for k, v in obs.items() if not k.endswith("-state")}

    @staticmethod
    def _space_for(key, value):
        value = np.asarray(value)
        if key.endswith("_image"):
            return spaces.Box(0, 255, shape=value.shape, dtype=np.uint8)
        return spaces.Box(-np.inf, np.inf, shape=value.shape, dtype=value.dtype)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs = self.env.reset(seed=seed)
        return self._filter(obs), {}

    def step(self, action):
        obs, reward, done, info = self.env.step(np.asarray(action, dtype=np.float64))
        evaluation = info["evaluate"]
        terminated = bool(evaluation["success"] or evaluation["unstable"])
        truncated = bool(done and not terminated)
        return self._filter(obs), reward, terminated, truncated, info

    def render(self):
        if self.render_mode == "rgb_array":
            name = self.env.public_camera_names[0] if self.env.public_camera_names else None
            if name is None:
                raise ValueError("render_mode='rgb_array' needs at least one camera in camera_names")
            return self.env._get_observations(force_update=True)[f"{name}_image"]
        return None

    def close(self):
        self.env.close()


def register_gym_env(spec):
    """Register `phaforce_bench/<spec.gym_id>` for a TaskSpec (idempotent; a spec without gym_id is skipped)."""
    if not spec.gym_id:
        return
    full_id = f"{GYM_NAMESPACE}/{spec.gym_id}"
    if full_id not in gym.registry:
        gym.register(id=full_id, entry_point="robosuite_tasks.gym_env:ContactRichGymEnv",
                     kwargs={"env_name": spec.env, "horizon": spec.horizon, **spec.env_kwargs})


def register_gym_envs():
    """Register the base scene and every registered task's Gymnasium id; later registrations follow."""
    import warnings

    from phaforce_bench.registry import TASKS

    if f"{GYM_NAMESPACE}/ContactRich-v0" not in gym.registry:
        gym.register(id=f"{GYM_NAMESPACE}/ContactRich-v0", entry_point="robosuite_tasks.gym_env:ContactRichGymEnv",
                     kwargs={"env_name": "ContactRichEnv"})
    if register_gym_env not in TASKS.listeners:
        TASKS.listeners.append(register_gym_env)
    for name in TASKS.names():
        try:
            register_gym_env(TASKS.get(name))
        except (ValueError, TypeError) as e:  # one broken outside task must not break `import robosuite_tasks`
            warnings.warn(f"task {name!r} not registered with Gymnasium: {e}", stacklevel=2)
