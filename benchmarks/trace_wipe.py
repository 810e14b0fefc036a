#!/usr/bin/env python
"""Closed-loop wiping trace: where on the board is a trained policy when the wipe is (or should be) over?

usage: python benchmarks/trace_wipe.py CHECKPOINT TASK [SEED ...]   (MUJOCO_GL=egl; TASK wipe-id or wipe-ood)
Prints, per seed, the steps at which the sponge is first held, first pressed on the board (F_n > 3 N), half and
95 % of the cells are erased and the sponge is lifted after wiping; then, once a second (24 steps), the sponge's
centre in the board frame (cm), F_n and the erased fraction. The expert's zig-zag runs three lanes at board
x = -5, 0, +5 cm between y = +-4.5 cm and lifts at the end of the third (x = +5, y = +4.5).
"""
import sys

import numpy as np

from phaforce_bench.lib.constants import CONTROL_FREQ
from phaforce_bench.core.executor import run_episode
from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.registry import get_task


def first(flags):
    idx = np.flatnonzero(flags)
    return int(idx[0]) if len(idx) else -1


def board_frame(points, board_pos, board_yaw):
    c, s = np.cos(board_yaw), np.sin(board_yaw)
    d = np.asarray(points)[:, :2] - np.asarray(board_pos)[:2]
    return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))


def main(ckpt, task, seeds):
    spec = get_task(task)
    env = spec.make_env("state")
    policy, _ = load_policy(ckpt, task=spec)
    for seed in seeds:
        ep, _ = run_episode(env, spec, policy, seed=seed)
        ev = ep.evaluations
        held = np.array([e["sponge_grasped"] for e in ev])
        force = np.array([e["normal_force"] for e in ev])
        erased = np.array([e["erased_fraction"] for e in ev])
        lifted = np.array([e["sponge_lifted"] for e in ev])
        pressed = first(force > 3.0)
        after = lifted & (np.arange(len(ev)) > max(pressed, 0)) if pressed >= 0 else np.zeros(len(ev), bool)
        g = ep.geometry
        xy = board_frame(ep.signals["tcp_pose"], g["board_pos"], g["board_yaw"]) * 100
        print(f"seed {seed}: success {ep.success}, length {ep.length}; held at {first(held)}, pressed at "
              f"{pressed}, 50 % erased at {first(erased >= 0.5)}, 95 % at {first(erased >= 0.95)}, "
              f"lifted after wiping at {first(after)}")
        for t in range(0, ep.length, CONTROL_FREQ):
            print(f"  t {t:3d}: board-frame TCP ({xy[t, 0]:6.1f}, {xy[t, 1]:6.1f}) cm, "
                  f"z {ep.signals['tcp_pose'][t, 2]:.3f}, F_n {force[t]:5.1f} N, erased {erased[t]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3:]] or [1000, 1001])
