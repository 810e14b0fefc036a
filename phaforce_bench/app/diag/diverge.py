"""Where does a changed setting first change a rollout, and what touched what there?

One policy, one seed, two settings of its task's environment: --env (A) and --env plus --against (B), e.g. the
flat board against the raised one. The executor and the policy's noise are seeded per trial, so the two rollouts
are identical step for step until the changed physics first reaches an observation. This prints the first control
step at which an observed signal (or the executed action) differs by more than --tol, which signals differ there,
and the contacts (geom pairs with their normal forces) whose force differs between A and B there (absent counts
as 0 N): the contact that set B on another path. Then each rollout's end (success, length, phase reached).

    phaforce-bench diag diverge --checkpoint runs/phaforce_wipe-id_seed1/policy.pt --task wipe-id --seeds 1002 \\
        --against board_raise=0.03
"""

import numpy as np

from phaforce_bench.app.diag.probe import add_probe_arguments, probe_from_args, write_rows
from phaforce_bench.app.options import config_override

SIGNALS = ("tcp_pose", "wrench", "gripper_width", "object_state")
MIN_CONTACT_FORCE = 0.5  # N: lighter contacts are resting noise, not what sets a rollout apart


def add_arguments(p):
    add_probe_arguments(p, seeds="1000")
    p.add_argument("--against", action="append", required=True, type=config_override, metavar="KEY=VALUE",
                   help="the second setting: this environment parameter on top of --env (repeatable)")
    p.add_argument("--tol", type=float, default=1e-6, help="the largest difference still counted as equal "
                                                           "(default 1e-6)")


def contacts(model, data, min_force=MIN_CONTACT_FORCE):
    """{'geom|geom': normal force (N)} of the current contacts above min_force, each pair named by its geoms (their
    bodies where a geom has no name), summed over a pair's contact points."""
    import mujoco

    def name(geom):
        return (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
                or mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[geom]))

    out, wrench = {}, np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        mujoco.mj_contactForce(model, data, i, wrench)
        pair = "|".join(sorted((name(c.geom1), name(c.geom2))))
        out[pair] = out.get(pair, 0.0) + float(wrench[0])
    return {k: v for k, v in sorted(out.items()) if v > min_force}


def contact_differences(a, b, min_force=MIN_CONTACT_FORCE):
    """{pair: (its force in a, in b)} of the pairs (contacts() dicts; 0 N where absent) whose normal forces differ by
    more than min_force: a contact only one rollout has, or one that presses harder in it."""
    pairs = sorted(set(a) | set(b))
    return {k: (a.get(k, 0.0), b.get(k, 0.0)) for k in pairs if abs(a.get(k, 0.0) - b.get(k, 0.0)) > min_force}


def first_difference(a, b, tol):
    """(the first step at which Episode b's observed signals or executed actions differ from a's by more than tol, or
    -1 over their common length; the names of those that differ there)."""
    n = min(a.length, b.length)
    series = {k: (a.signals[k], b.signals[k]) for k in SIGNALS if k in a.signals and k in b.signals}
    series["action"] = (a.actions, b.actions)
    gaps = {k: np.abs(np.asarray(x[:n], float) - np.asarray(y[:n], float)).reshape(n, -1).max(axis=1)
            for k, (x, y) in series.items()}
    over = np.stack([g > tol for g in gaps.values()], axis=1)
    steps = np.flatnonzero(over.any(axis=1))
    if not len(steps):
        return -1, []
    t = int(steps[0])
    return t, [k for k, g in gaps.items() if g[t] > tol]


class _ContactLog:
    """wrap_actor: the contacts of the state each observation is computed from, one entry per control step."""

    def __init__(self):
        self.steps = []

    def __call__(self, actor, env, spec):
        log, model, data = self, env.sim.model._model, env.sim.data._data

        class Logged:
            def __getattr__(self, name):
                return getattr(actor, name)

            def reset(self, obs):
                log.steps = []
                actor.reset(obs)

            def act(self, obs):
                log.steps.append(contacts(model, data))
                return actor.act(obs)
        return Logged()


def _end(ep, spec, seed):
    """How the episode ends, as its evaluation record scores it (core.scoring.score_trial)."""
    from phaforce_bench.core.scoring import score_trial

    row = score_trial(spec, ep, 0, seed)
    return {k: row[k] for k in ("success", "length", "termination_reason", "phase_reached", "funnel")}


def main(args):
    from phaforce_bench.core.registry import get_task

    against = get_task(args.task).check_env_overrides(dict(args.against), "--against")  # before the checkpoint loads
    log = _ContactLog()
    probe = probe_from_args(args, wrap_actor=log)
    rows = []
    for seed in args.seeds:
        a, _ = probe.episode(seed)
        a_contacts = log.steps
        b, _ = probe.episode(seed, **against)
        b_contacts = log.steps
        t, which = first_difference(a, b, args.tol)
        row = {"seed": seed, "first_difference": t, "differ": which, "a": _end(a, probe.spec, seed),
               "b": _end(b, probe.spec, seed)}
        for side, setting in (("a", dict(args.env) or "the task's"), ("b", f"+ {against}")):
            end = row[side]
            print(f"seed {seed}, {side.upper()} ({setting}): success {end['success']}, length {end['length']}, "
                  f"{end['termination_reason']} in phase {end['phase_reached']!r}")
        if t < 0:
            print("  the rollouts never differ over their common length")
        else:
            near = range(max(t - 1, 0), min(t + 2, len(a_contacts), len(b_contacts)))
            row["contacts"] = [{"t": s, "differ": contact_differences(a_contacts[s], b_contacts[s])} for s in near]
            print(f"  first differ at step {t}: {', '.join(which)}")
            for c in row["contacts"]:
                if c["differ"]:
                    touching = ", ".join(f"{k} {fa:.1f} -> {fb:.1f} N" for k, (fa, fb) in c["differ"].items())
                    print(f"  step {c['t']}, contacts A -> B: {touching}")
        rows.append(row)
    probe.close()
    write_rows(args, rows, against=against)
