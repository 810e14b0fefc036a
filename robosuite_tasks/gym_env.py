"""Gymnasium interface to the robosuite task environments."""

import gymnasium as gym
import numpy as np
import robosuite
from gymnasium import spaces

from phaforce_bench.lib.constants import CONTROL_FREQ, SUCCESS_HOLD_STEPS
from robosuite_tasks.cameras import CAMERA_MJCF_NAMES, DEFAULT_CAMERA_SIZE
from robosuite_tasks.contact_env import ACTION_QUAT_TOL, check_seed

GYM_NAMESPACE = "phaforce_bench"
RENDER_CAMERA = "left"  # what render_mode="rgb_array" shows when the env has no camera observables


def _float32_inside(low, high):
    """float32 bounds rounded inward, so a float32 sample cast back to float64 stays in [low, high]."""
    lo, hi = np.asarray(low, dtype=np.float32), np.asarray(high, dtype=np.float32)
    lo = np.where(lo.astype(np.float64) < low, np.nextafter(lo, np.float32(np.inf)), lo)
    hi = np.where(hi.astype(np.float64) > high, np.nextafter(hi, np.float32(-np.inf)), hi)
    return lo, hi


class ContactRichGymEnv(gym.Env):
    """A robosuite ContactRichEnv (or task subclass) behind the Gymnasium API.

    Observations are a Dict of the env's own keys (wrench, wrench_hist, tcp_pose, gripper_width,
    `<camera>_image`, plus task keys), each space with the dtype and shape reset/step return. The
    action is the env's 8-D absolute TCP pose + width, a float32 Box with the env's finite
    `action_spec`: the workspace box around the robot base, quaternion components in [-1, 1], the
    gripper width range. Any non-zero quaternion is accepted: the wrapper scales it to unit norm (one
    already within the env's tolerance is passed on unchanged and the env normalises it), so every
    `action_space.sample()` is a valid action; a zero quaternion has no orientation and is an error.
    `terminated` is set once the task's success condition has held for 0.5 s (protocol v3: info["success_held"]) or
    on a simulation instability, `truncated` at the horizon.
    `render_mode="rgb_array"` shows the first camera, or the `left` camera if the env has none.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_FREQ}

    def __init__(self, env_name="ContactRichEnv", render_mode=None, **env_kwargs):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r}: expected None or one of {self.metadata['render_modes']}")
        if ":" in env_name:  # a "module:Class" reference (TaskSpec.env): importing it registers the class
            from phaforce_bench.lib.refs import resolve

            env_name = resolve(env_name).__name__
        env_kwargs.setdefault("robots", "Rizon4s")
        if render_mode == "rgb_array":
            env_kwargs.setdefault("has_offscreen_renderer", True)  # render() draws a camera even without camera obs
        self.env = robosuite.make(env_name, **env_kwargs)
        self.render_mode = render_mode
        obs = self.env.reset()
        self._held = 0  # consecutive steps the task's success condition has held (protocol v3)
        self.observation_space = spaces.Dict({k: self._space_for(k, v) for k, v in self._filter(obs).items()})
        self.action_space = spaces.Box(*_float32_inside(*self.env.action_spec), dtype=np.float32)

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
        seed = check_seed(seed)  # before Gymnasium's own check, which refuses numpy ints
        super().reset(seed=seed)
        obs = self.env.reset(seed=seed)
        self._held = 0  # consecutive steps the task's success condition has held
        return self._filter(obs), {}

    def step(self, action):
        obs, reward, done, info = self.env.step(self.unit_quaternion_action(action))
        evaluation = info["evaluate"]
        # Protocol v3: success is the condition held for SUCCESS_HOLD_STEPS (0.5 s), not a momentary touch.
        self._held = self._held + 1 if evaluation["success"] else 0
        info["success_held"] = self._held >= SUCCESS_HOLD_STEPS
        terminated = bool(info["success_held"] or evaluation["unstable"])
        truncated = bool(done and not terminated)
        return self._filter(obs), reward, terminated, truncated, info

    @staticmethod
    def unit_quaternion_action(action):
        """`action` as float64 with its quaternion (entries 3:7) scaled to unit norm; zero is a ValueError."""
        a = np.array(action, dtype=np.float64)
        if a.shape != (8,):
            return a  # the env's parse_action names the expected shape
        norm = np.linalg.norm(a[3:7])
        if norm == 0.0:
            raise ValueError(f"action quaternion (xyzw) {a[3:7]} is zero: it has no orientation; "
                             "any non-zero quaternion is scaled to unit norm")
        if np.isfinite(norm) and abs(norm - 1.0) > ACTION_QUAT_TOL:
            a[3:7] /= norm
        return a

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self.env.public_camera_names:
            name = self.env.public_camera_names[0]
            return self.env._get_observations(force_update=True)[f"{name}_image"]
        return self.env.sim.render(camera_name=CAMERA_MJCF_NAMES[RENDER_CAMERA], width=DEFAULT_CAMERA_SIZE,
                                   height=DEFAULT_CAMERA_SIZE)[::-1].copy()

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

    from phaforce_bench.core.registry import TASKS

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
