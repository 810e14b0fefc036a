"""Where env.step's time goes, per task: the share of each part of a control step (issue 24's profile).

    python benchmarks/substep_profile.py [TASK ...] [--steps 240]

Replays the expert's episode of seed 0 (as `phaforce-bench perf --substeps` does) with a wall-clock timer around
each part of env.step: the physics (mj_step1, mj_step2), the impedance law, the F/T reading, the task's
per-substep physics, and the per-control-step work (set_target, observables, evaluate via _post_action, ...).
Prints, per task, each part's share of env.step and its microseconds per physics substep. The timers cost ~1 us
a call, so the small parts read a little high; the first replay (numba's compiled functions load) is not timed.
"""

import argparse
import time
import types
from contextlib import contextmanager

import mujoco

PER_SUBSTEP = (("mj_step1", "physics: mj_step1"), ("mj_step2", "physics: mj_step2"))
CONTROLLER = (("apply", "impedance law (per substep)"), ("set_target", "set_target (per control step)"))
SENSOR = (("accumulate", "F/T reading (per substep)"), ("sample", "F/T sample (per control step)"))
ENV = (("_physics_substep", "task physics (per substep)"), ("_post_action", "evaluate + reward (per control step)"),
       ("_update_observables", "observables (per control step)"), ("_get_observations", "observation dict"),
       ("parse_action", "parse_action"), ("_check_instability", "instability check"))


@contextmanager
def _timed(owner, name, label, totals):
    """Time every call of owner.name into totals[label] while the context is open."""
    original = getattr(owner, name)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[label] = totals.get(label, 0.0) + time.perf_counter() - start

    setattr(owner, name, timed)
    try:
        yield
    finally:
        setattr(owner, name, original)


def profile(task, steps=240, seed=0):
    """{label: seconds} over one timed replay, the replay's total seconds and its substep count."""
    from contextlib import ExitStack

    import robosuite_tasks.contact_env as contact_env
    from phaforce_bench.app.perf import _env_seconds, _expert_actions
    from phaforce_bench.core.registry import get_task
    from robosuite_tasks.controller import CartesianImpedanceController
    from robosuite_tasks.wrench import FlangeWrenchSensor

    spec = get_task(task)
    env = spec.make_env()
    actions = _expert_actions(env, spec, steps, seed)
    _env_seconds(env, actions, seed)  # warm-up: compiled functions loaded, caches filled
    totals = {}
    # The env calls mujoco.mj_step1/2 through its module: a stand-in module with timed copies.
    proxy = types.SimpleNamespace(**{k: getattr(mujoco, k) for k in dir(mujoco) if not k.startswith("__")})
    with ExitStack() as stack:
        stack.callback(setattr, contact_env, "mujoco", mujoco)
        contact_env.mujoco = proxy
        for owner, parts in ((proxy, PER_SUBSTEP), (CartesianImpedanceController, CONTROLLER),
                             (FlangeWrenchSensor, SENSOR), (type(env), ENV)):
            for name, label in parts:
                stack.enter_context(_timed(owner, name, label, totals))
        total = _env_seconds(env, actions, seed)
    env.close()
    return totals, total, env.n_substeps * len(actions)


def format_profile(task, totals, total, substeps):
    rows = [f"{task}: env.step {1e6 * total / substeps:.0f} us per substep", "",
            "| part | share of env.step | us per substep |", "|---|---|---|"]
    for label, seconds in sorted(totals.items(), key=lambda kv: -kv[1]):
        rows.append(f"| {label} | {100 * seconds / total:.1f} % | {1e6 * seconds / substeps:.1f} |")
    rest = total - sum(totals.values())
    rows.append(f"| the rest (the substep loop, step's own lines) | {100 * rest / total:.1f} % "
                f"| {1e6 * rest / substeps:.1f} |")
    return "\n".join(rows)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tasks", nargs="*", default=["charger", "usb", "drawer", "wipe-id"])
    parser.add_argument("--steps", type=int, default=240)
    args = parser.parse_args()
    for name in args.tasks:
        print(format_profile(name, *profile(name, args.steps)), end="\n\n")
