#!/usr/bin/env python
"""After the seating: how hard does a trained policy press a plug it has seated, and does it keep it seated?

usage: python benchmarks/trace_seated.py CHECKPOINT TASK [SEED ...]   (MUJOCO_GL=egl; TASK charger or usb)
Prints, per seed, the first step seated (the task's success test true), whether it is seated at the horizon, and
F_z over the steps after the first seating (median and minimum: pressing reads negative), against the
demonstrations' own figures (the expert stops 12-20 steps after seating; its F_z there is never below -9 N on
charger). A stop-at-success evaluation would count every seated trial; the task's success counts the end state.
"""
import sys

import numpy as np

from phaforce_bench.core.executor import run_episode
from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.registry import get_task


def main(ckpt, task, seeds):
    spec = get_task(task)
    env = spec.make_env("state")
    policy, _ = load_policy(ckpt, task=spec)
    rows = []
    for seed in seeds:
        ep, _ = run_episode(env, spec, policy, seed=seed)
        seated = np.array([bool(e["success"]) for e in ep.evaluations])
        fz = ep.signals["wrench"][:, 2]
        first = int(np.argmax(seated)) if seated.any() else -1
        after = fz[first:] if first >= 0 else np.zeros(0)
        rows.append((seed, first, bool(seated[-1]), np.median(after) if len(after) else np.nan,
                     after.min() if len(after) else np.nan))
        print(f"seed {seed}: first seated at step {first}, seated at the end {bool(seated[-1])}, F_z after seating "
              f"median {rows[-1][3]:.1f} N, min {rows[-1][4]:.1f} N", flush=True)
    env.close()
    pressed = [r for r in rows if r[1] >= 0]
    if pressed:
        print(f"{policy.name} on {task}: seated {len(pressed)}/{len(rows)}, kept {sum(r[2] for r in pressed)}; "
              f"median over trials of the post-seating median F_z {np.median([r[3] for r in pressed]):.1f} N")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3:]] or [1000, 1001, 1002])
