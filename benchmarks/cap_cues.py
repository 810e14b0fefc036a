#!/usr/bin/env python
"""What does PhaForce's contact-aware phase predictor (CAP) read to say "in contact"? Per episode, over the steps
the sponge presses the board (F_n > 3 N), CAP's contact probability p_t^c at the Fast rate on the real frame and on
the same frame edited two ways, the policy acting on the real one throughout:
  - "no force": the wrench history H_w replaced by zeros (free space);
  - "demo height": the TCP and sponge heights (proprio z, object-state sponge z) lowered by board_raise, i.e. where
    the same pose would be over the demonstrations' board.
If p_c falls with "no force" the force drives it; if it rises with "demo height" on a raised board, CAP keys on the
absolute height the demonstrations pressed at.

usage: python benchmarks/cap_cues.py CHECKPOINT TASK RAISE[,RAISE...] [SEED ...]   (MUJOCO_GL=egl; state mode)
"""
import sys

import numpy as np
from phaforce_bench.executor import run_episode
from phaforce_bench.policy import load_policy
from phaforce_bench.policy.tensors import obs_tensors
from phaforce_bench.registry import get_task

PRESSING_N = 3.0
Z = 2  # index of the height in proprio (TCP position first) and in the object state (sponge position first)


def probe(policy, board_raise):
    """Wrap policy.correct so each Fast-rate call also records p_c on the edited frames: [(real, no force, demo h)]."""
    rows, correct = [], policy.correct

    def p_contact(obs):
        visual, wrench, proprio = policy._frames(obs_tensors(obs))  # as PhaForcePolicy.correct reads it
        return float(policy.contact_and_phase(visual, wrench, proprio)[0][0])

    def wrapped(obs, *args):
        no_force = {**obs, "wrench_hist": np.zeros_like(obs["wrench_hist"])}
        lowered = {k: np.array(v, copy=True) for k, v in obs.items()}
        lowered["proprio"][..., Z] -= board_raise
        lowered["object_state"][..., Z] -= board_raise
        rows.append((p_contact(obs), p_contact(no_force), p_contact(lowered)))
        return correct(obs, *args)

    policy.correct = wrapped
    return rows


def main(ckpt, task, raises, seeds):
    spec = get_task(task)
    print("| board_raise | seed | pressing steps | median F_n (N) | p_c | p_c, no force | p_c, demo height |")
    print("|---|---|---|---|---|---|---|")
    for r in raises:
        env = spec.make_env("state", board_raise=r)
        for seed in seeds:
            policy, _ = load_policy(ckpt, task=spec)
            policy_rows = probe(policy, r)
            ep, _ = run_episode(env, spec, policy, seed=seed)
            force = np.array([e["normal_force"] for e in ep.evaluations])
            rows = np.array(policy_rows)[: len(force)]
            pressing = force[: len(rows)] > PRESSING_N
            if not pressing.any():
                print(f"| {r} | {seed} | 0 | - | - | - | - |", flush=True)
                continue
            med = np.median(rows[pressing], axis=0)
            print(f"| {r} | {seed} | {int(pressing.sum())} | {np.median(force[pressing]):.1f} | {med[0]:.2f} | "
                  f"{med[1]:.2f} | {med[2]:.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [float(x) for x in sys.argv[3].split(",")], [int(s) for s in sys.argv[4:]] or
         [1000, 1002])
