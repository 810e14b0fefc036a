"""The slow-fast executor: any policy, any task, f_c = 24 Hz control with the Slow planner at f_s = 6 Hz.

Timeline (control steps t). Every f_c / f_s = 4 steps the planner is called on the observations up
to t; its chunk a_{t:t+H_a-1} becomes available only at t + L (simulated planner latency, default
L = 3 steps = 125 ms, the paper's ~120 ms). Until then the previous chunk keeps executing. When the
fresh chunk arrives, its first L steps are discarded (latency matching, as in UMI / RDP): they were
planned for instants that have already passed, so execution resumes at chunk index L. At the very
start there is no previous chunk and the arm holds its initial pose for those L steps, and the gripper
its opening; if it starts holding the task's object (its opening below TaskSpec.gripper_held_below, the
plug-in tasks), it stays closed on it at the task's closed level: commanding the measured opening of a
held object ends the squeeze (the plug slid 17 mm in the fingers during the hold until this was fixed).

The chunk a method plans is a phaforce_bench.core.policy.Chunk: its actions and an optional payload. The
executor keeps the chunk actually executing (after latency matching) and hands it, with the index of
the current step in it, to `correct()`: RDP's decoder re-decodes the latent of the executing chunk,
not of a newer one still "in flight".

Every control step a method with a Fast corrector is called: its FastOutput either carries a
residual twist delta_xi_t, integrated by phaforce_bench.core.fast.ResidualIntegrator and composed as
T_t = T_t^slow o Delta T_t^fast (PhaForce), or an absolute action that replaces the slow one (RDP).
The executor is an actor of phaforce_bench.core.rollout.rollout, the one episode loop of the project,
and records per step what the metrics and plots need.
"""

from dataclasses import dataclass

import numpy as np
import torch

from phaforce_bench.lib.constants import CONTROL_FREQ, PLAN_FREQ, SUCCESS_HOLD_STEPS
from phaforce_bench.core.data import obs_from_history, snap_to_levels
from phaforce_bench.core.fast import DEFAULT_LEAK, ResidualIntegrator
from phaforce_bench.core.policy.base import Chunk
from phaforce_bench.core.rollout import rollout


# Bumped when a change to the executor changes what a trained policy does: results of different versions do not
# compare (core/versions.py says which older records carry over). 2: the start hold keeps a held object squeezed
# (version 1 released the plug). 3: a residual corrector sees the slow pose with its standing offset.
EXECUTOR_VERSION = 3


@dataclass
class ExecutorConfig:
    control_freq: int = CONTROL_FREQ  # f_c
    plan_freq: int = PLAN_FREQ  # f_s
    latency_steps: int = 3  # L: planner latency in control steps, discarded from each fresh chunk
    leak: float = DEFAULT_LEAK  # lambda of the Fast offset integrator

    def __post_init__(self):
        if self.plan_freq <= 0 or self.control_freq % self.plan_freq:
            raise ValueError(f"plan_freq={self.plan_freq} must divide control_freq={self.control_freq}")
        if self.latency_steps < 0:
            raise ValueError(f"latency_steps={self.latency_steps}: expected >= 0")

    @property
    def replan_every(self):
        return self.control_freq // self.plan_freq


class SlowFastActor:
    """Runs `policy` (phaforce_bench.core.policy.Policy) with planner latency, latency matching and Fast correction."""

    done = False
    done_reason = "horizon"

    def __init__(self, policy, spec, config=None):
        self.policy, self.spec = policy, spec
        self.config = config or ExecutorConfig()
        c = policy.config
        self.obs_mode, self.cameras, self.n_obs = c.obs_mode, tuple(c.cameras), c.n_obs_steps
        self.gripper_obs, self.held_below, self.held_above = c.gripper_obs, spec.gripper_held_below, spec.gripper_held_above
        self.gripper_levels = None
        if c.gripper_command == "levels":
            if not spec.gripper_levels:
                raise ValueError(f"{policy.name} commands the gripper by levels, but task {spec.name!r} declares none "
                                 f"(TaskSpec.gripper_levels)")
            self.gripper_levels = spec.gripper_levels
        if self.config.latency_steps + self.config.replan_every > c.horizon:
            raise ValueError(f"latency {self.config.latency_steps} + replan interval {self.config.replan_every} steps "
                             f"exceed the chunk horizon H_a = {c.horizon}: the chunk would run out before the next")
        self.integrator = ResidualIntegrator(leak=self.config.leak)
        self.phase = spec.phase_names[0]

    def reset(self, obs):
        self.policy.reset()
        self.integrator.reset()
        self.t = 0
        self.history = []
        self.chunk, self.chunk_start = None, 0  # the chunk being executed and the step it was planned at
        self.pending = None  # (chunk, planned_at): computed, not yet available
        pos, quat, width = obs["tcp_pose"][:3], obs["tcp_pose"][3:], np.atleast_1d(obs["gripper_width"])
        if self.held_below and width[0] < self.held_below:  # holding the object: keep squeezing it
            width = np.array([min(self.spec.gripper_levels, default=0.0)])
        self.hold = np.concatenate((pos, quat, width))
        self.records = {k: [] for k in ("slow_action", "executed_action", "chunk_index", "contact_prob",
                                        "phase_belief", "delta_xi", "offset", "plan_step")}

    def _slow_action(self):
        """The slow command of step t: from the chunk in execution, or the hold pose before the first one."""
        if self.chunk is None:
            return self.hold, -1
        index = min(self.t - self.chunk_start, len(self.chunk) - 1)  # past the chunk's end: hold its last step
        return self.chunk.actions[index], index

    def _policy_obs(self, history, n_obs):
        return obs_from_history(history, self.obs_mode, self.cameras, n_obs, self.gripper_obs, self.held_below,
                                self.held_above)

    def act(self, obs):
        cfg = self.config
        self.history = (self.history + [obs])[-self.n_obs:]
        if self.t % cfg.replan_every == 0:  # Slow planner, f_s
            chunk = Chunk.of(self.policy.plan(self._policy_obs(self.history, self.n_obs)))
            self.pending = (chunk, self.t)
            self.records["plan_step"].append(self.t)
        if self.pending is not None and self.t >= self.pending[1] + cfg.latency_steps:
            self.chunk, self.chunk_start = self.pending  # latency matching: resumes at index t - planned_at = L
            self.pending = None
        slow, index = self._slow_action()
        executed, out = slow, None
        if self.policy.has_corrector:  # Fast corrector, f_c
            # The corrector sees the pose commanded before its new correction, T_slow o Delta T_{t-1}: in the
            # demonstrations it trains on there is no offset, so the command it saw was the one executed, and a
            # plan-to-TCP gap meant the contact's compression (F / K). Handing it the bare slow pose would make
            # that gap grow with its own offset, a force it reads but that is not there.
            commanded = self.integrator.compose(slow) if self.integrator.offset.any() else slow
            out = self.policy.correct(self._policy_obs([obs], 1), commanded, index, self.chunk)
            if out is not None and out.action is not None:
                executed = np.asarray(out.action, dtype=np.float64)
            elif out is not None and out.delta_xi is not None:
                self.integrator.update(out.delta_xi, contact_prob=out.contact_prob)
                executed = self.integrator.compose(slow)  # T_t = T_slow o Delta T_fast
        if self.gripper_levels is not None:  # the gripper takes only the task's declared levels
            executed = np.array(executed)
            executed[7] = snap_to_levels(executed[7], self.gripper_levels)
        if out is not None and out.phase_belief is not None:
            self.phase = self.spec.phase_names[int(np.argmax(out.phase_belief))]
        r = self.records
        r["slow_action"].append(np.array(slow))
        r["executed_action"].append(np.array(executed))
        r["chunk_index"].append(index)
        r["contact_prob"].append(out.contact_prob if out is not None else np.nan)
        r["phase_belief"].append(out.phase_belief if out is not None and out.phase_belief is not None else None)
        r["delta_xi"].append(out.delta_xi if out is not None and out.delta_xi is not None else np.zeros(6))
        r["offset"].append(self.integrator.offset.copy())
        self.t += 1
        return executed


class ShiftedPerception:
    """A diagnostic intervention: the actor perceives the scene lower than it stands by a shift (m) that may vary
    with the state, the TCP's z and the task's object heights (TaskSpec.object_height_dims) of every observation,
    and its commands are raised back by the same shift. Forces, images and everything relative are as measured.

    make_shift() is called at each reset (after the env's, so it may read the episode's geometry) and returns
    shift(obs) -> m for one observation. Where the shift equals a raised surface's height, the policy sees the
    demonstrations' heights while the contact is the raised surface's: what it then does differently from the plain
    run is what the absolute height made it do."""

    def __init__(self, actor, make_shift, object_height_dims=()):
        self.actor, self.make_shift, self.dims = actor, make_shift, list(object_height_dims)
        self.shift, self.last_shift = None, 0.0

    def __getattr__(self, name):  # phase, done, done_reason, records: the actor's
        return getattr(self.actor, name)

    def _seen(self, obs):
        self.last_shift = float(self.shift(obs))
        obs = dict(obs)
        obs["tcp_pose"] = np.array(obs["tcp_pose"], dtype=np.float64)
        obs["tcp_pose"][2] -= self.last_shift
        if self.dims and "object_state" in obs:
            obs["object_state"] = np.array(obs["object_state"], dtype=np.float64)
            obs["object_state"][self.dims] -= self.last_shift
        return obs

    def reset(self, obs):
        self.shift = self.make_shift()
        self.actor.reset(self._seen(obs))

    def act(self, obs):
        action = np.array(self.actor.act(self._seen(obs)), dtype=np.float64)
        action[2] += self.last_shift
        return action


def run_episode(env, spec, policy, seed, config=None, record_images=False, max_steps=None, early_stop=True,
                wrap_actor=None):
    """One evaluation episode of `policy` on `env`: (Episode, the executor's per-step records).

    `seed` fixes the env's reset and the policy's sampling noise: the torch RNG is seeded with it
    inside a fork, so an episode is reproducible and the caller's RNG state is left as it was.
    Protocol v3: the episode ends once the task's success condition has held for SUCCESS_HOLD_STEPS (0.5 s), and
    that hold is its success; early_stop=False runs on to the horizon and scores the state at the end (the
    protocol before v3, for diagnostics), the hold's step recorded all the same.
    wrap_actor: a diagnostic's intervention between the env and the actor, wrap_actor(actor) -> an actor (e.g. a
    ShiftedPerception); the records are then the inner actor's.
    """
    actor = SlowFastActor(policy, spec, config)
    runner = wrap_actor(actor) if wrap_actor is not None else actor
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        episode = rollout(env, spec, lambda: runner, seed, record_images=record_images, max_steps=max_steps,
                          success_hold=SUCCESS_HOLD_STEPS, stop_on_success=early_stop)
    return episode, actor.records
