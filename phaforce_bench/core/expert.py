"""Scripted experts: the base class every task's expert subclasses, and teleoperation-like noise.

An expert sees what a policy sees plus the perceived object state (`env.perceived_state()`,
the per-episode noisy pose estimate; never the true geometry), and emits the env's 8-D absolute
action at f_c. Its internal `phase` is kept only to measure the labeller's agreement; labels come
from recorded signals (`TaskSpec.labeller`).
"""

import numpy as np

from phaforce_bench.lib.constants import CONTROL_DT, GRIPPER_WIDTH_RANGE
from phaforce_bench.lib.geometry import axis_angle_to_quat, quat_multiply


class TeleopNoise:
    """Smooth pose jitter like a teleoperator's hand: an Ornstein-Uhlenbeck process per axis.

    Stationary std `pos_std` (m) and `rot_std` (rad), correlation time `tau` (s), sampled at f_c.
    """

    def __init__(self, rng, pos_std=0.001, rot_std=np.deg2rad(0.5), tau=0.5, dt=CONTROL_DT):
        self.rng = rng
        self.a = np.exp(-dt / tau)
        self.std = np.array([pos_std] * 3 + [rot_std] * 3)
        self.state = np.zeros(6)

    def reset(self):
        self.state = self.rng.normal(0.0, 1.0, 6) * self.std

    def sample(self):
        self.state = self.a * self.state + np.sqrt(1 - self.a**2) * self.std * self.rng.normal(0.0, 1.0, 6)
        return self.state.copy()


class ScriptedExpert:
    """Base of the per-task state-machine experts.

    Subclasses implement `_act(obs) -> (pos (3,), quat xyzw (4,), width)` and set `self.phase`
    (a phase name of the task) and `self.done` (True once the task is finished and held ~0.5 s).
    """

    def __init__(self, env, rng, teleop_noise=True):
        self.env = env
        self.rng = rng
        self.noise = TeleopNoise(rng) if teleop_noise else None
        self.phase = None
        self.done = False
        self.t = 0

    def reset(self, obs):
        self.t = 0
        self.done = False
        if self.noise is not None:
            self.noise.reset()
        self._reset(obs)

    def _reset(self, obs):
        pass

    def act(self, obs) -> np.ndarray:
        pos, quat, width = self._act(obs)
        self.t += 1
        if self.noise is not None:
            n = self.noise.sample()
            pos = np.asarray(pos) + n[:3]
            quat = quat_multiply(quat, axis_angle_to_quat(n[3:]))
        return np.concatenate((pos, quat, [float(np.clip(width, *GRIPPER_WIDTH_RANGE))]))

    def _act(self, obs):
        raise NotImplementedError("subclasses implement _act(obs)")
