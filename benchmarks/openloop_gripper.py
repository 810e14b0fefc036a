#!/usr/bin/env python
"""Open-loop gripper check: the width a policy's chunks command on its demonstrations' own observations.

usage: python benchmarks/openloop_gripper.py CHECKPOINT DATASET [--demos demo_0 demo_3] [--steps 0 4 8 16 40 70]
       [--samples 8] [--inference-steps N]
For each demo and step t, samples chunks from the demo's observation at t (one per noise seed) and prints
the smallest commanded width of each beside the demo's own. A policy that commands a close on the
training data's own approach frames fails before any closed-loop feedback is involved.
"""
import argparse

import numpy as np
import torch

from phaforce_bench.core.data import SequenceDataset
from phaforce_bench.core.policy import load_policy


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("checkpoint")
    p.add_argument("data")
    p.add_argument("--demos", nargs="+", default=["demo_0", "demo_3"])
    p.add_argument("--steps", nargs="+", type=int, default=[0, 4, 8, 16, 40, 70])
    p.add_argument("--samples", type=int, default=8)
    p.add_argument("--inference-steps", type=int, help="DDIM steps (default: the policy's)")
    args = p.parse_args()
    policy, _ = load_policy(args.checkpoint)
    if args.inference_steps:
        policy.head.inference_steps = args.inference_steps
    c = policy.config
    ds = SequenceDataset(args.data, task=policy.task.demo_task, obs_mode=c.obs_mode, cameras=c.cameras,
                         n_obs_steps=c.n_obs_steps, horizon=c.horizon, demos=args.demos, fields=(),
                         gripper_obs=c.gripper_obs)
    for demo_pos, demo in enumerate(ds.demos):
        idx = np.flatnonzero(ds.index[:, 0] == demo_pos)
        for t in args.steps:
            item = ds[idx[min(t, len(idx) - 1)]]
            obs = {k: v.numpy() for k, v in item["obs"].items()}
            mins = [np.asarray(policy.plan(obs, generator=torch.Generator().manual_seed(s)))[:, 7].min()
                    for s in range(args.samples)]
            print(f"{demo} t={t:3d}: demo width command min {item['action'].numpy()[:, -1].min():.3f} m; "
                  f"sampled chunks' min {np.round(mins, 3)}")


if __name__ == "__main__":
    main()
