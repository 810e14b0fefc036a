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
from trace_fast import pressing  # the one definition of a pressing step (F_n > 3 N), beside this script

from phaforce_bench.core.executor import run_episode
from phaforce_bench.core.policy import load_policy
from phaforce_bench.core.policy.tensors import obs_tensors
from phaforce_bench.core.registry import get_task

Z = 2  # index of the height in proprio (TCP position first) and in the object state (sponge position first)


class CueProbe:
    """Wraps policy.correct: each Fast-rate call also records CAP's p_c on the real frame and the two edited ones,
    (real, no force, demo height), into `rows`; `board_raise` is how far the height edit lowers the frame."""

    def __init__(self, policy):
        self.policy, self.correct, self.rows, self.board_raise = policy, policy.correct, [], 0.0
        policy.correct = self.wrapped

    def p_contact(self, obs):
        visual, wrench, proprio = self.policy._frames(obs_tensors(obs))  # as PhaForcePolicy.correct reads it
        return float(self.policy.contact_and_phase(visual, wrench, proprio)[0][0])

    def wrapped(self, obs, *args):
        no_force = {**obs, "wrench_hist": np.zeros_like(obs["wrench_hist"])}
        lowered = {k: np.array(v, copy=True) for k, v in obs.items()}
        lowered["proprio"][..., Z] -= self.board_raise
        lowered["object_state"][..., Z] -= self.board_raise
        self.rows.append((self.p_contact(obs), self.p_contact(no_force), self.p_contact(lowered)))
        return self.correct(obs, *args)


def main(ckpt, task, raises, seeds):
    spec = get_task(task)
    policy, _ = load_policy(ckpt, task=spec)
    probe = CueProbe(policy)
    print("| board_raise | seed | pressing steps | median F_n (N) | p_c | p_c, no force | p_c, demo height |")
    print("|---|---|---|---|---|---|---|")
    for r in raises:
        env = spec.make_env("state", board_raise=r)
        probe.board_raise = r
        for seed in seeds:
            probe.rows.clear()
            ep, _ = run_episode(env, spec, policy, seed=seed)
            force, pressed = pressing(ep)  # one row per control step, as the evaluations
            if not pressed.any():
                print(f"| {r} | {seed} | 0 | - | - | - | - |", flush=True)
                continue
            med = np.median(np.array(probe.rows)[pressed], axis=0)
            print(f"| {r} | {seed} | {int(pressed.sum())} | {np.median(force[pressed]):.1f} | {med[0]:.2f} | "
                  f"{med[1]:.2f} | {med[2]:.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [float(x) for x in sys.argv[3].split(",")], [int(s) for s in sys.argv[4:]] or
         [1000, 1002])
