"""Run a scripted expert through one episode and keep what the dataset and the metrics need."""

from dataclasses import dataclass, field

import numpy as np

from phaforce_bench.lib.constants import SIGNAL_KEYS


@dataclass
class Episode:
    """One recorded episode. Per-step arrays are aligned: obs_t, the action a_t taken from it."""

    seed: int
    signals: dict  # wrench (T,6), tcp_pose (T,7), gripper_width (T,1), object_state (T,D) in state mode
    actions: np.ndarray  # (T, 8) executed actions
    images: dict  # "<camera>_image" -> (T, H, W, 3) uint8 (image mode)
    evaluations: list  # evaluate() dict after each step
    expert_phase: np.ndarray  # (T,) the expert's own phase index (for labeller agreement only)
    success: bool
    termination_reason: str
    geometry: dict = field(default_factory=dict)  # the episode's true task geometry
    states: np.ndarray = None  # (T, S) MuJoCo state from which obs_t was computed (robomimic "states")
    # The step at which the task's success condition had held for `success_hold` steps (None: it never did, or
    # the rollout did not count holds). An evaluation episode ends there (protocol v3).
    success_step: int = None

    @property
    def length(self):
        return len(self.actions)


def rollout(env, spec, make_actor, seed, record_images=True, max_steps=None, success_hold=0, stop_on_success=False):
    """Reset `env` with `seed`, run an actor until it is done (or the horizon), return an Episode.

    `make_actor()` is called after the reset and returns an object with reset(obs), act(obs) -> (8,),
    `phase` (a phase name of `spec`), `done` and optionally `done_reason`: a scripted expert, a
    nominal-trajectory replay, later a policy behind the executor.

    success_hold: count holds of the success condition; Episode.success_step is the step at which it has held for
    this many consecutive steps. stop_on_success: end the episode there (termination reason "success"), and the
    episode's success is that hold (protocol v3); otherwise success is the state at the episode's end (a scripted
    expert's, which stops by itself; an evaluation run to the horizon with --no-early-stop).
    """
    if stop_on_success and success_hold < 1:
        raise ValueError(f"stop_on_success needs success_hold >= 1 (steps), got {success_hold}")
    obs = env.reset(seed=seed)
    actor = make_actor()
    actor.reset(obs)
    geometry = env.task_geometry()
    keys = list(SIGNAL_KEYS) + ["object_state"]
    cams = [k for k in obs if k.endswith("_image")] if record_images else []
    signals = {k: [] for k in keys}
    images = {k: [] for k in cams}
    actions, evaluations, phases, states = [], [], [], []
    reason = "horizon"
    held, success_step = 0, None
    for step in range(max_steps or spec.horizon):
        action = actor.act(obs)
        # The perceived object state is kept in both modes (image-mode obs do not carry it).
        obs.setdefault("object_state", env.object_state())
        for k in keys:
            signals[k].append(np.array(obs[k], dtype=np.float64))
        states.append(env.sim.get_state().flatten())
        for k in cams:
            images[k].append(obs[k])
        phases.append(spec.phase_index(actor.phase))
        actions.append(action)
        obs, _, done, info = env.step(action)
        evaluations.append(info["evaluate"])
        held = held + 1 if info["evaluate"]["success"] else 0
        if success_hold and held == success_hold and success_step is None:
            success_step = step
            if stop_on_success:
                reason = "success"
                break
        if info["termination_reason"] not in (None, "horizon"):
            reason = info["termination_reason"]
            break
        if actor.done:
            reason = getattr(actor, "done_reason", "expert_done")
            break
        if done:
            break
    if stop_on_success:
        success = success_step is not None
    else:
        success = bool(evaluations[-1]["success"]) if evaluations else False
    return Episode(
        seed=seed,
        signals={k: np.stack(v) for k, v in signals.items()},
        actions=np.stack(actions),
        images={k: np.stack(v) for k, v in images.items()},
        evaluations=evaluations,
        expert_phase=np.array(phases, dtype=np.int64),
        success=success,
        termination_reason=reason,
        geometry=geometry,
        states=np.stack(states),
        success_step=success_step,
    )


def rollout_expert(env, spec, seed, expert_seed=None, record_images=True, max_steps=None):
    """Run `spec.expert` for one episode (its noise seeded from `seed` unless `expert_seed` is given)."""
    rng = np.random.default_rng(seed + 1_000_003 if expert_seed is None else expert_seed)
    return rollout(env, spec, lambda: spec.make_expert(env, rng), seed, record_images, max_steps)


def label_agreement(spec, episode):
    """Fraction of steps where the labeller's phase equals the expert's own phase."""
    _, phase = spec.labeller(episode.signals, episode.geometry)
    return float(np.mean(np.asarray(phase) == episode.expert_phase))
