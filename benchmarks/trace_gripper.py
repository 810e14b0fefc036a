#!/usr/bin/env python
"""Closed-loop gripper trace: when does a trained policy first command a close, vs the experts in its dataset?

usage: python benchmarks/trace_gripper.py CHECKPOINT TASK DATASET [SEED ...]   (MUJOCO_GL=egl)
Prints, per seed, the first control step whose executed width command is < 3 cm, the TCP z there, the measured
width 30 steps later, and success; then the same for the first two demos of DATASET. A policy that closes far
earlier than the experts, with the measured width near 0 afterwards, is closing on nothing.
(The project's copy of ../shared/tools/trace-gripper.py, on the registry's module names.)
"""
import sys

import h5py
import numpy as np

from phaforce_bench.executor import run_episode
from phaforce_bench.policy import load_policy
from phaforce_bench.registry import get_task

CLOSED_BELOW = 0.03  # m: a width command below this is a close


def main(ckpt, task, data, seeds):
    spec = get_task(task)
    env = spec.make_env("state")
    policy, _ = load_policy(ckpt, task=spec)
    for s in seeds:
        ep, rec = run_episode(env, spec, policy, seed=s)
        ex = np.array(rec["executed_action"])
        w, tcp = ep.signals["gripper_width"][:, 0], ep.signals["tcp_pose"]
        closed = ex[:, 7] < CLOSED_BELOW
        fc = int(np.argmax(closed)) if closed.any() else -1
        print(f"policy seed {s}: first close cmd at step {fc}, tcp z {tcp[fc, 2]:.3f}, "
              f"width 30 steps later {w[min(fc + 30, len(w) - 1)]:.3f}, success {ep.success}")
    with h5py.File(data, "r") as f:
        for d in ("demo_0", "demo_1"):
            a, z, ww = f[f"data/{d}/actions"][:], f[f"data/{d}/obs/tcp_pose"][:, 2], f[f"data/{d}/obs/gripper_width"][:, 0]
            fc = int(np.argmax(a[:, 7] < CLOSED_BELOW))
            print(f"expert {d}: first close at step {fc}, tcp z {z[fc]:.3f}, "
                  f"width 30 steps later {ww[min(fc + 30, len(ww) - 1)]:.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:4], [int(s) for s in sys.argv[4:]] or [1000, 1001])
