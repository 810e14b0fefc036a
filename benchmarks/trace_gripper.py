#!/usr/bin/env python
"""Closed-loop gripper trace: when does a trained policy first command a close, vs the experts in its dataset?

usage: python benchmarks/trace_gripper.py CHECKPOINT TASK DATASET [SEED ...]   (MUJOCO_GL=egl)
Prints, per seed, the first control step whose executed width command is < 3 cm, the TCP z there, the measured
width 30 steps later, and success; on a seed that is also a demonstration's (the dataset's seeds), how far
that close is from the demonstration's own (a close far from it is a close in mid-air); then the first two
demos of DATASET. (The project's copy of ../shared/tools/trace-gripper.py, on phaforce_bench.app.diag.closes.)
"""
import sys

import h5py
import numpy as np

from phaforce_bench.app.diag.closes import demo_close, episode_close
from phaforce_bench.core.executor import run_episode
from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.registry import get_task


def demo_of_seed(f, seed):
    for name in f["data"]:
        if int(f[f"data/{name}"].attrs.get("seed", -1)) == seed:
            return name
    return None


def main(ckpt, task, data, seeds):
    spec = get_task(task)
    env = spec.make_env("state")
    policy, _ = load_policy(ckpt, task=spec)
    with h5py.File(data, "r") as f:
        for s in seeds:
            ep, rec = run_episode(env, spec, policy, seed=s)
            close = episode_close(ep, rec)
            if close is None:
                print(f"policy seed {s}: never commands a close, success {ep.success}")
                continue
            line = (f"policy seed {s}: first close cmd at step {close.step}, tcp z {close.tcp_pos[2]:.3f}, "
                    f"width 30 steps later {close.width_after:.3f}, success {ep.success}")
            demo = demo_of_seed(f, s)
            if demo is not None:
                ref = demo_close(f, demo)
                line += (f"; {demo} (same seed) closes at step {ref.step}, "
                         f"{1000 * np.linalg.norm(close.tcp_pos - ref.tcp_pos):.0f} mm away")
            print(line)
        for d in ("demo_0", "demo_1"):
            ref = demo_close(f, d)
            print(f"expert {d}: first close at step {ref.step}, tcp z {ref.tcp_pos[2]:.3f}, "
                  f"width 30 steps later {ref.width_after:.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:4], [int(s) for s in sys.argv[4:]] or [1000, 1001])
