"""Teacher-as-corrector replay: can the Fast mechanism work at all on a task?

Before any network is trained, execute a nominal trajectory (e.g. a demonstration recorded in-distribution)
on a shifted environment with the task's physical-prior teacher standing in for the Fast corrector:

    delta_xi_t = p_t^c sum_k p_t^(k) delta_xi*_{t,k}      (TaskSpec.mixed_teacher, paper Eq. fast_teacher_mix)
    xi_t = lambda xi_{t-1} + delta_xi_t                    (ResidualIntegrator)
    T_t = T_t^slow o Delta T_t^fast(xi_t)                  (ResidualIntegrator.compose)

The phase belief p_t is the one-hot of the nominal trajectory's own labelled phase at step t (the schedule a
perfect CAP would give for that trajectory; it is not re-estimated from the shifted run). The contact
probability p_t^c is a logistic function of the measured force magnitude |F| (centre 2 N, width 0.5 N): ~0
in free space under the sensor's noise, ~1 in firm contact. Generic over tasks: everything task-specific
comes from the TaskSpec.

The integrator leaks only out of contact (lambda_t = 1 - (1 - lambda)(1 - p_t^c), see phaforce_bench/core/fast.py):
in firm contact it is a pure integral, so the 3.4 cm offset that the raised wiping board needs leaves no
steady force error.

The replay is a Policy (NominalTeacherPolicy) run by the slow-fast executor, the loop every method uses.
"""

from dataclasses import dataclass

import numpy as np

from phaforce_bench.core.executor import ExecutorConfig, run_episode
from phaforce_bench.core.fast import DEFAULT_LEAK
from phaforce_bench.core.policy.base import Chunk, FastOutput, Policy, PolicyConfig
from phaforce_bench.core.rollout import Episode

CONTACT_FORCE_CENTER = 2.0  # N: |F| at which p_t^c = 0.5
CONTACT_FORCE_WIDTH = 0.5  # N: logistic width (p^c = 0.12 at 1 N, 0.88 at 3 N)


def contact_prob_from_wrench(wrench, center=CONTACT_FORCE_CENTER, width=CONTACT_FORCE_WIDTH):
    """p_t^c = sigmoid((|F| - center) / width) from the measured wrench (6,): a smooth contact gate."""
    force = float(np.linalg.norm(np.asarray(wrench, dtype=np.float64)[:3]))
    return float(1.0 / (1.0 + np.exp(-(force - center) / width)))


@dataclass
class TeacherReplay:
    """A replayed episode and the corrector's per-step quantities (all (T, ...) aligned with the steps)."""

    episode: Episode  # executed actions, signals, evaluate() dicts; expert_phase holds the phase schedule
    contact_prob: np.ndarray  # (T,) p_t^c
    delta_xi: np.ndarray  # (T, 6) per-step residual twist delta_xi_t, TCP frame
    offset: np.ndarray  # (T, 6) integrated offset xi_t composed onto the nominal action


def _validate(spec, nominal_actions, phase_schedule):
    actions = np.asarray(nominal_actions, dtype=np.float64)
    if actions.ndim != 2 or actions.shape[1] != 8 or len(actions) == 0:
        raise ValueError(f"nominal_actions has shape {actions.shape}: expected (T, 8) absolute TCP pose + width, T >= 1")
    if phase_schedule is None:
        return actions, None
    schedule = np.array([spec.phase_index(p) if isinstance(p, str) else int(p) for p in phase_schedule])
    if schedule.shape != (len(actions),):
        raise ValueError(f"phase_schedule has {schedule.shape} entries for {len(actions)} actions: expected one per step")
    if schedule.min() < 0 or schedule.max() >= spec.num_phases:
        raise ValueError(f"phase_schedule holds indices outside [0, {spec.num_phases}) of task {spec.name!r}")
    return actions, schedule


class NominalTeacherPolicy(Policy):
    """The nominal trajectory as the Slow plan and, with `teacher`, the task's teacher as the Fast
    corrector: the teacher-as-corrector check run through the slow-fast executor like any method.

    plan() returns the nominal slice a_{t:t+H_a-1} (held at its last step past the end); correct()
    returns delta_xi_t = p_t^c sum_k p_t^(k) delta_xi*_{t,k} with p_t the one-hot of the schedule's
    phase at t, where t = the executing chunk's payload (the nominal step it starts at) + chunk_index.
    Run it with latency_steps = 0 (no network thinks here).
    """

    name = "nominal_teacher"

    def __init__(self, spec, actions, schedule, replan_every, teacher=True, contact_prob_fn=contact_prob_from_wrench,
                 horizon=16):
        super().__init__(PolicyConfig(method=self.name, obs_mode="state", n_obs_steps=1, horizon=horizon), shapes={})
        self.spec, self.actions, self.schedule = spec, actions, schedule
        self.replan_every, self.has_corrector, self.contact_prob_fn = replan_every, teacher, contact_prob_fn

    def reset(self):
        self.t = 0

    def plan(self, obs_seq):
        idx = np.minimum(np.arange(self.t, self.t + self.config.horizon), len(self.actions) - 1)
        chunk = Chunk(self.actions[idx], payload=self.t)  # payload: the nominal step the chunk starts at
        self.t += self.replan_every
        return chunk

    def correct(self, obs, slow_action, chunk_index, chunk):
        k = int(self.schedule[min(chunk.payload + chunk_index, len(self.schedule) - 1)])
        wrench = obs["wrench_hist"][-1, -1].astype(np.float64)  # the newest sample
        p_c = self.contact_prob_fn(wrench)  # p_t^c
        belief = self.spec.one_hot(k)
        return FastOutput(delta_xi=self.spec.mixed_teacher(wrench, belief, p_c), contact_prob=p_c, phase_belief=belief)


def _replay(env, spec, actions, schedule, seed, teacher, leak=DEFAULT_LEAK, contact_prob_fn=contact_prob_from_wrench):
    config = ExecutorConfig(latency_steps=0, leak=leak)
    policy = NominalTeacherPolicy(spec, actions, schedule, config.replan_every, teacher, contact_prob_fn)
    # the demonstration's actions, all of them: a replay is compared with the expert's own episode, not scored
    episode, records = run_episode(env, spec, policy, seed, config, max_steps=len(actions), early_stop=False)
    n = episode.length
    return TeacherReplay(
        episode=episode,
        contact_prob=np.array(records["contact_prob"][:n]) if teacher else np.zeros(n),
        delta_xi=np.stack(records["delta_xi"][:n]),
        offset=np.stack(records["offset"][:n]),
    )


def replay_with_teacher(env, spec, nominal_actions, phase_schedule, seed=None, leak=DEFAULT_LEAK,
                        contact_prob_fn=contact_prob_from_wrench):
    """Execute `nominal_actions` (T, 8) on `env` (reset with `seed`) with the task's teacher as the Fast corrector.

    Args:
        env: the (shifted) environment; reset here with `seed`.
        spec: the TaskSpec whose phases, subspaces and teachers route the correction.
        nominal_actions: (T, 8) the slow plan, e.g. a demonstration's executed actions.
        phase_schedule: (T,) phase (index or name) of each nominal step: the phase belief is its one-hot.
        leak: lambda of the ResidualIntegrator.
        contact_prob_fn: wrench (6,) -> p_t^c in [0, 1].
    Returns:
        TeacherReplay; stops early on a simulation instability or the env's horizon.
    """
    actions, schedule = _validate(spec, nominal_actions, phase_schedule)
    if phase_schedule is None:
        raise ValueError("phase_schedule is required: the teacher is routed by the nominal trajectory's phases")
    return _replay(env, spec, actions, schedule, seed, True, leak, contact_prob_fn)


def replay_open_loop(env, spec, nominal_actions, phase_schedule=None, seed=None):
    """Execute `nominal_actions` unchanged (no corrector): what a policy that memorised the demonstration does."""
    actions, schedule = _validate(spec, nominal_actions, phase_schedule)
    return _replay(env, spec, actions, schedule, seed, False)


def shift_replay_figures(nominal_spec, shifted_spec, seeds, leak=DEFAULT_LEAK):
    """The (a)/(b) validity figures of a distribution shift, over `seeds`.

    Per seed: the expert's demonstration on `nominal_spec`'s env, its labelled phases as the schedule, then
    on `shifted_spec`'s env (same seed) the demonstration replayed open loop and with the teacher as corrector.
    Returns {"open_loop" | "teacher": {"success_rate": ..., <episode metric>: mean over seeds}}, the
    metrics computed over the phases labelled from each replay's own signals.
    """
    return _replays(nominal_spec, seeds, shifted_spec, {
        "open_loop": lambda env, demo, schedule, seed: replay_open_loop(env, shifted_spec, demo.actions, schedule,
                                                                        seed=seed),
        "teacher": lambda env, demo, schedule, seed: replay_with_teacher(env, shifted_spec, demo.actions, schedule,
                                                                         seed=seed, leak=leak)})


def scaled_teachers(spec, scale):
    """`spec` with every phase's teacher delta_xi*_{t,k} multiplied by `scale` (the gains alpha times it)."""
    from dataclasses import replace

    def scaled(teacher):
        return None if teacher is None else lambda wrench: scale * teacher(wrench)

    return replace(spec, phases=tuple(replace(p, teacher=scaled(p.teacher)) for p in spec.phases))


def teacher_gain_figures(nominal_spec, shifted_spec, seeds, scales, leak=DEFAULT_LEAK):
    """{scale: figures}: the expert's demonstrations on `nominal_spec` replayed on `shifted_spec`'s env with its
    teachers scaled by each of `scales` as the Fast corrector (scaled_teachers; 1 = the paper's gains), the
    figures as shift_replay_figures' "teacher": how strong a correction this simulation's contact wants."""
    return _replays(nominal_spec, seeds, shifted_spec, {
        scale: (lambda env, demo, schedule, seed, s=scaled_teachers(shifted_spec, scale):
                replay_with_teacher(env, s, demo.actions, schedule, seed=seed, leak=leak)) for scale in scales})


def _replays(nominal_spec, seeds, shifted_spec, replays):
    """{name: figures} of each replay(env, demo, schedule, seed) -> TeacherReplay in `replays`, run on
    `shifted_spec`'s env after the expert's demonstration on `nominal_spec`'s, for every seed."""
    from phaforce_bench.core.rollout import rollout_expert

    nominal_env, shifted_env = nominal_spec.make_env("state"), shifted_spec.make_env("state")
    runs = {name: [] for name in replays}
    for seed in seeds:
        demo = rollout_expert(nominal_env, nominal_spec, seed, record_images=False)
        schedule = nominal_spec.labeller(demo.signals, demo.geometry)[1]
        for name, replay in replays.items():
            runs[name].append(replay(shifted_env, demo, schedule, seed).episode)
    nominal_env.close()
    shifted_env.close()
    out = {}
    for name, episodes in runs.items():
        fig = {"success_rate": float(np.mean([e.success for e in episodes]))}
        if shifted_spec.episode_metrics:
            per = [shifted_spec.episode_metrics(e.evaluations, shifted_spec.labeller(e.signals, e.geometry)[1])
                   for e in episodes]
            fig.update({k: float(np.nanmean([p[k] for p in per])) for k in per[0]})
        out[name] = fig
    return out
