#!/usr/bin/env python
"""Does the Fast corrector absorb a raised board? Per episode, over the steps the sponge presses the board
(F_n > 3 N): the median F_n, the median believed phase and contact probability, the Fast offset xi_t along the
TCP's z (the integrator of phaforce_bench/core/fast.py, bounded at 5 cm) and how often it is at its bound, and the slow
plan's command height against the demonstrations' (board_raise 0) for the same seed.

usage: python benchmarks/trace_fast.py CHECKPOINT TASK RAISE[,RAISE...] [SEED ...]   (MUJOCO_GL=egl)
e.g.   python benchmarks/trace_fast.py results/cpu/runs/phaforce_wipe-id/policy.pt wipe-id 0,0.02,0.04 1000 1001
"""
import sys

import numpy as np

from phaforce_bench.core.executor import run_episode
from phaforce_bench.core.fast import MAX_OFFSET_TRANSLATION
from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.registry import get_task

PRESSING_N = 3.0


def pressing(episode):
    """(F_n (T,), the steps the sponge presses the board (T,) bool) of an episode."""
    force = np.array([e["normal_force"] for e in episode.evaluations])
    return force, force > PRESSING_N


def trace(env, policy, spec, board_raise, seed):
    ep, rec = run_episode(env, spec, policy, seed=seed)
    force, pressed = pressing(ep)
    offset = np.array(rec["offset"])  # xi_t (6,), TCP frame: z is the tool axis, into the board
    belief = [b for b, p in zip(rec["phase_belief"], pressed) if p and b is not None]
    believed = np.array([spec.phase_names[int(np.argmax(b))] for b in belief]) if belief else np.array([])
    at_bound = np.linalg.norm(offset[:, :3], axis=1) >= 0.999 * MAX_OFFSET_TRANSLATION
    slow_z = np.array([a[2] for a in rec["slow_action"]])
    row = {"raise": board_raise, "seed": seed, "success": ep.success, "pressing_steps": int(pressed.sum())}
    if pressed.any():
        row.update(F_n=float(np.median(force[pressed])),
                   wiping_belief=float(np.mean(believed == "wiping")) if len(believed) else float("nan"),
                   contact_prob=float(np.nanmedian(np.array(rec["contact_prob"])[pressed])),
                   xi_z_cm=float(np.median(offset[pressed, 2]) * 100),
                   at_bound=float(np.mean(at_bound[pressed])),
                   slow_z=float(np.median(slow_z[pressed])))
    return row


def main(ckpt, task, raises, seeds):
    spec = get_task(task)
    policy, _ = load_policy(ckpt, task=spec)
    print("| board_raise | seed | success | pressing steps | median F_n (N) | believed `wiping` | p_c | xi_z (cm) "
          "| at the 5 cm bound | slow plan z (m) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in raises:
        env = spec.make_env("state", board_raise=r)
        for seed in seeds:
            row = trace(env, policy, spec, r, seed)
            if row["pressing_steps"] == 0:
                print(f"| {r} | {seed} | {row['success']} | 0 | - | - | - | - | - | - |")
                continue
            print(f"| {r} | {seed} | {row['success']} | {row['pressing_steps']} | {row['F_n']:.1f} | "
                  f"{row['wiping_belief']:.0%} | {row['contact_prob']:.2f} | {row['xi_z_cm']:+.2f} | "
                  f"{row['at_bound']:.0%} | {row['slow_z']:.3f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [float(x) for x in sys.argv[3].split(",")], [int(s) for s in sys.argv[4:]] or
         [1000, 1001])
