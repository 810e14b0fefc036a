#!/usr/bin/env python
"""How much of the object state reaches a planner before the grasp? (issue 23: w/o ORI's close at the start pose)

On the demonstrations' frames before the expert commands its close (phase `pick`, the width command still open),
plan chunks from the real frame and from the same frame with the sponge's perceived x-y moved by D (every
observation frame, 4 noise seeds each, the same seeds for both), and report the following gain: how far the
chunk's last planned TCP x-y moves, over D (1 = the plan goes where the sponge is seen; 0 = the plan does not
read where the sponge is). Also the share of chunks that command a close (width < 3 cm) on those open frames:
a planner that closes there fails before any closed-loop feedback is involved. No environment: the frames come
from the dataset.

usage: python benchmarks/object_state_reach.py DATA CHECKPOINT [CHECKPOINT ...]
"""

import sys

SPONGE_XY = (0, 1)  # the sponge's x-y in the wiping tasks' object_state (robosuite_tasks/wiping/env.py)


def reach(checkpoint, data, shift=0.02, demos=8, frames=40, samples=4):
    """(number of frames, median following gain, share of chunks commanding a close) for one checkpoint."""
    import numpy as np
    import torch

    from phaforce_bench.app.diag.closes import CLOSED_BELOW as CLOSED
    from phaforce_bench.app.diag.probe import demo_frames
    from phaforce_bench.core.policy import load_policy

    policy, _ = load_policy(checkpoint)
    ds = demo_frames(policy, data, [f"demo_{i}" for i in range(demos)], fields=("labels",))
    pick = policy.task.phase_names.index("pick")
    candidates = [i for i in range(len(ds)) if int(ds[i]["phase"].reshape(-1)[-1]) == pick
                  and float(ds[i]["action"][:, -1].min()) > CLOSED]
    chosen = sorted(np.random.default_rng(0).choice(candidates, size=min(frames, len(candidates)), replace=False))
    gains, closes = [], []
    for i in chosen:
        item, ends = ds[i], []
        for d in (0.0, shift):
            obs = {k: v.clone().numpy() for k, v in item["obs"].items()}
            obs["object_state"][..., SPONGE_XY[0]] += d
            chunks = [np.asarray(policy.plan(obs, generator=torch.Generator().manual_seed(s))) for s in range(samples)]
            ends.append(np.mean([ch[-1, :2] for ch in chunks], axis=0))
            if not d:
                closes += [float(ch[:, 7].min() < CLOSED) for ch in chunks]
        gains.append((ends[1][0] - ends[0][0]) / shift)
    return len(chosen), float(np.median(gains)), float(np.mean(closes))


if __name__ == "__main__":
    import torch

    torch.set_num_threads(1)
    args = sys.argv[1:]
    if len(args) < 2:
        raise SystemExit(__doc__)
    for ckpt in args[1:]:
        n, gain, closing = reach(ckpt, args[0])
        print(f"{ckpt}: {n} open pick frames; following gain (chunk end x per sponge x, median) {gain:+.2f}; "
              f"chunks commanding a close {closing:.0%}")
