"""Where the env's substep time goes against raw mj_step, in process CPU time (robust on a loaded machine).

    python benchmarks/substep_gap.py [TASK ...]        # default: usb drawer

Per task, over the expert's episode of seed 0 (the states `phaforce-bench perf --substeps` replays), microseconds
per physics substep of: env.step; the mj_step1 + mj_step2 calls inside it (wrapped with a timer, ~2 us
included); the same two half-steps from the replayed states with the controls frozen; raw mj_step from them.
The best of `REPEATS` alternated runs. BENCHMARKS.md, "Speed and scale (issue 24), third session".
"""

import sys
import time

import mujoco

from phaforce_bench.app import perf
from phaforce_bench.core.registry import get_task

REPEATS = 3


def _env_cpu_seconds(env, actions):
    env.reset(seed=0)
    start = time.process_time()
    for a in actions:
        env.step(a)
    return time.process_time() - start


def _replayed_cpu_seconds(model, states, n_substeps, split):
    """mj_step (or mj_step1 + mj_step2) n_substeps times from each state, its controls as recorded."""
    data, kind, total = mujoco.MjData(model), mujoco.mjtState.mjSTATE_INTEGRATION, 0.0
    for state in states:
        mujoco.mj_setState(model, data, state, kind)
        start = time.process_time()
        for _ in range(n_substeps):
            if split:
                mujoco.mj_step1(model, data)
                mujoco.mj_step2(model, data)
            else:
                mujoco.mj_step(model, data)
        total += time.process_time() - start
    return total


def _half_steps_inside(env, actions):
    """CPU seconds of the mj_step1 / mj_step2 calls env.step makes (the module's references, swapped for timed ones)."""
    import robosuite_tasks.contact_env as contact_env

    spent, step1, step2 = [0.0], mujoco.mj_step1, mujoco.mj_step2

    def timed(function):
        def call(m, d):
            start = time.process_time()
            function(m, d)
            spent[0] += time.process_time() - start
        return call

    contact_env.mujoco.mj_step1, contact_env.mujoco.mj_step2 = timed(step1), timed(step2)
    try:
        _env_cpu_seconds(env, actions)
    finally:
        contact_env.mujoco.mj_step1, contact_env.mujoco.mj_step2 = step1, step2
    return spent[0]


def substep_gap(task, steps=240):
    spec = get_task(task)
    env = spec.make_env()
    try:
        actions = perf._expert_actions(env, spec, steps, 0)
        states = perf._replay_states(env, actions, 0)
        model, n = env.sim.model._model, env.n_substeps
        runs = {"env.step": [], "half-steps inside env.step": [], "half-steps, controls frozen": [],
                "raw mj_step, controls frozen": []}
        for _ in range(REPEATS):
            runs["env.step"].append(_env_cpu_seconds(env, actions))
            runs["half-steps inside env.step"].append(_half_steps_inside(env, actions))
            runs["half-steps, controls frozen"].append(_replayed_cpu_seconds(model, states, n, split=True))
            runs["raw mj_step, controls frozen"].append(_replayed_cpu_seconds(model, states, n, split=False))
    finally:
        env.close()
    return {k: min(v) / (n * len(actions)) * 1e6 for k, v in runs.items()}


def main(argv):
    for task in argv or ("usb", "drawer"):
        print(task, ", ".join(f"{k}: {v:.1f} us" for k, v in substep_gap(task).items()))


if __name__ == "__main__":
    main(sys.argv[1:])
