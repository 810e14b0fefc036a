"""The probe every rollout diagnostic shares, and the options they share.

A Probe loads one policy checkpoint (core.policy.load_policy, refusing a task with other phases), builds its task's
environment once per setting, and rolls it out over seeds through the one executor (core.executor.run_episode, as
`phaforce-bench eval` does). What a diagnostic records beside the episode comes from two hooks: `on_correct(fn)`
calls fn before every Fast-rate policy.correct call (one call per control step) and collects what it returns in
`probe.steps`; the per-episode rows are what the diagnostic computes from each (Episode, executor records, steps).

Shared options: --checkpoint, --task, --seeds (1000-1019, 1000,1002 or both mixed), --env KEY=VALUE (a parameter the
task's environment declares, on top of the task's, e.g. --env board_raise=0.02; --env horizon=48 shortens the
episodes; checked before the checkpoint loads) and --out (the diagnostic's rows as JSON, written by write-then-rename).
"""

import argparse
import math
import re
from pathlib import Path

import numpy as np

from phaforce_bench.app.options import command_record, config_override
from phaforce_bench.lib.io import atomic_write_json, check_writable

_SEED_PART = re.compile(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?")


def seed_list(text):
    """argparse type of --seeds: "1000-1019" (both ends included), "1000,1002", or both ("1000-1003,1010")."""
    seeds = []
    for part in text.split(","):
        m = _SEED_PART.fullmatch(part)
        if not m:
            raise argparse.ArgumentTypeError(f"{text!r}: expected seeds like 1000-1019 or 1000,1002")
        lo, hi = int(m[1]), int(m[2] if m[2] is not None else m[1])
        if hi < lo:
            raise argparse.ArgumentTypeError(f"{part.strip()!r}: a range runs upward, e.g. {hi}-{lo}")
        seeds.extend(range(lo, hi + 1))
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"{text!r}: a seed is given twice")
    return seeds


seed_list.__name__ = "seeds"


def float_list(text):
    """argparse type: "0,0.02,0.04" -> [0.0, 0.02, 0.04]."""
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected numbers separated by commas, e.g. 0,0.02") from None


float_list.__name__ = "numbers"


def add_out_argument(p):
    p.add_argument("--out", metavar="PATH", help="also write the rows as JSON here (write-then-rename)")


def add_env_argument(p):
    p.add_argument("--env", action="append", default=[], type=config_override, metavar="KEY=VALUE",
                   help="set a parameter the task's environment declares, e.g. --env board_raise=0.02; "
                        "--env horizon=48 ends the episodes after 48 control steps")


def add_probe_arguments(p, seeds="1000,1001", checkpoint_help="the policy checkpoint (policy.pt)"):
    """--checkpoint, --task, --seeds (default `seeds`), --env, --no-early-stop, --out."""
    p.add_argument("--checkpoint", required=True, metavar="PATH", help=checkpoint_help)
    p.add_argument("--task", required=True, help="the task to roll out on (phaforce-bench tasks lists them)")
    p.add_argument("--seeds", type=seed_list, default=seed_list(seeds), metavar="SEEDS",
                   help=f"episode seeds: a range 1000-1019, a list 1000,1002 or both (default {seeds})")
    add_env_argument(p)
    p.add_argument("--no-early-stop", dest="early_stop", action="store_false",
                   help="run each episode to the horizon (what a policy does after success; the protocol before "
                        "v3) instead of ending it once success has held for 0.5 s")
    add_out_argument(p)


def add_board_raise_argument(p, default="0"):
    p.add_argument("--board-raise", type=float_list, default=float_list(default), metavar="RAISE[,RAISE...]",
                   help=f"board heights above the demonstrations' (m), one environment each (default {default})")


def env_overrides(args, *swept):
    """--env as a dict of typed values, checked against each --task (TaskSpec.check_env_overrides); ValueError if it
    sets a parameter the diagnostic sweeps with its own option."""
    from phaforce_bench.core.registry import get_task

    env = dict(args.env)
    for key in swept:
        if key in env:
            raise ValueError(f"--env {key}=...: set it with --{key.replace('_', '-')}")
    tasks = getattr(args, "task", None) or ()  # one name, or a list (a diagnostic over tasks); none: checked later
    for task in [tasks] if isinstance(tasks, str) else tasks:
        env = get_task(task).check_env_overrides(env)
    return env


def check_out(args):
    """Refuse an unwritable --out before any episode runs."""
    if getattr(args, "out", None):
        check_writable(args.out, "--out")


def check_file(path, option):
    """FileNotFoundError naming `option` unless `path` is a file."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"{option} {path}: no such file")


def demo_frames(policy, data, demos=None, fields=()):
    """The demonstrations in `data` as `policy` sees them (core.data.SequenceDataset with its observation frames,
    chunk horizon, wrench window and gripper observation): what a diagnostic plans from without an environment."""
    from phaforce_bench.core.data import SequenceDataset

    c = policy.config
    return SequenceDataset(data, task=policy.task.demo_task, obs_mode=c.obs_mode, cameras=c.cameras,
                           n_obs_steps=c.n_obs_steps, horizon=c.horizon, wrench_window=c.wrench_window, demos=demos,
                           fields=fields, gripper_obs=c.gripper_obs)


def _plain(value):
    """JSON-ready: numpy scalars and arrays as Python numbers and lists, NaN as null."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_rows(args, rows, **extra):
    """--out: {"diagnostic", the command's record, "rows", **extra} as JSON; nothing without --out."""
    if not getattr(args, "out", None):
        return
    record = {k: v for k, v in command_record(None).items() if k != "results"}
    atomic_write_json(args.out, _plain({"diagnostic": args.diagnostic, **record, "rows": rows, **extra}))
    print(f"wrote {args.out}")


class Probe:
    """One policy on one task: episodes over seeds through the executor, with per-step hooks.

    checkpoint: a policy.pt; task: a registered task name; env: environment parameters on top of the task's;
    early_stop: end an episode once success has held for 0.5 s (protocol v3), else run it to the horizon;
    wrap_actor(actor, env, spec): an intervention between the env and the executor's actor (run_episode's wrap_actor).
    """

    def __init__(self, checkpoint, task, env=None, early_stop=True, wrap_actor=None):
        from phaforce_bench.core.policy import load_policy
        from phaforce_bench.core.registry import get_task

        self.spec = get_task(task)
        self.env_overrides = self.spec.check_env_overrides(env or {})  # before the checkpoint loads
        self.policy, self.meta = load_policy(checkpoint, task=self.spec)
        self.steps = []  # what the on_correct hooks returned, one entry per Fast-rate call of this episode
        self._hook = None
        self._env, self._env_key = None, None
        self.early_stop = early_stop
        self.wrap_actor = wrap_actor

    def on_correct(self, record):
        """Call record(obs, slow_action, chunk_index, chunk) before each policy.correct; keep its return in steps."""
        if self._hook is not None:
            raise ValueError("a Probe takes one on_correct hook")  # one list of steps, one meaning per entry
        correct, self._hook = self.policy.correct, record

        def wrapped(obs, *args):
            self.steps.append(record(obs, *args))
            return correct(obs, *args)

        self.policy.correct = wrapped

    def env(self, **params):
        """The task's environment with --env and `params` set, built once per distinct setting in a row."""
        key = sorted({**self.env_overrides, **params}.items())
        if key != self._env_key:
            self.close()
            self._env = self.spec.make_env(self.policy.config.obs_mode, **dict(key))
            self._env_key = key
        return self._env

    def episode(self, seed, **params):
        """(Episode, the executor's per-step records) of `seed`; `steps` holds the hooks' records of it."""
        from phaforce_bench.core.executor import run_episode

        env = self.env(**params)
        self.steps = []
        wrap = (lambda actor: self.wrap_actor(actor, env, self.spec)) if self.wrap_actor is not None else None
        return run_episode(env, self.spec, self.policy, seed=seed, early_stop=self.early_stop, wrap_actor=wrap)

    def close(self):
        if self._env is not None:
            self._env.close()
        self._env, self._env_key = None, None


def probe_from_args(args, *swept, wrap_actor=None):
    """A Probe of --checkpoint on --task with --env (refusing the `swept` parameters in it), after checking that
    --out can be written."""
    check_out(args)
    return Probe(args.checkpoint, args.task, env_overrides(args, *swept), getattr(args, "early_stop", True), wrap_actor)
