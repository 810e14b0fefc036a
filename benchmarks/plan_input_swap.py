#!/usr/bin/env python
"""Which observation input makes a closed-loop plan close the gripper where the demonstration's frame does not?
(issue 23: PhaForce w/o ORI closes at the start pose in closed loop, never on its demonstrations' own frames)

Rolls the policy out on one evaluation seed for PLANS plans from plan FIRST (through the one executor, as `eval` does),
keeps the observation each plan was made from, and sets it beside the demonstration's frame at the same control
step. For each input (the wrench history, the proprioception, the object state) it then plans again with that one
input replaced by the demonstration's (4 noise seeds) and prints the smallest commanded width: the input whose swap
turns a close (< 3 cm) back into an open gripper is the one the close comes from. No training; a few seconds.

usage: python benchmarks/plan_input_swap.py CHECKPOINT DATA [TASK (wipe-id)] [SEED (1000)] [DEMO (demo_0)] [PLANS (5)]
       [FIRST (0): the first plan compared]
"""

import sys


def swap(checkpoint, data, task="wipe-id", seed=1000, demo="demo_0", plans=5, first=0, samples=4):
    """Rows (step, closed-loop min width, {input: max |closed loop - demo|}, {input: min width with it swapped})."""
    import numpy as np
    import torch

    from phaforce_bench.app.diag.probe import Probe, demo_frames
    from phaforce_bench.lib.constants import CONTROL_FREQ, PLAN_FREQ

    interval = CONTROL_FREQ // PLAN_FREQ  # control steps per plan, f_c / f_s
    probe = Probe(checkpoint, task, {"horizon": interval * (first + plans)})
    policy = probe.policy
    captured, plan = [], policy.plan

    def keep(obs, *args, **kwargs):
        chunk = plan(obs, *args, **kwargs)
        captured.append(({k: np.array(v) for k, v in obs.items()}, np.asarray(chunk)))
        return chunk

    policy.plan = keep
    probe.episode(seed)
    policy.plan = plan
    ds = demo_frames(policy, data, [demo])
    rows = []
    for i, (obs, chunk) in enumerate(captured[:first + plans]):
        if i < first:
            continue
        t = interval * i
        frame = {k: v.numpy() for k, v in ds[min(t, len(ds) - 1)]["obs"].items()}
        diff = {k: float(np.abs(obs[k] - frame[k]).max()) for k in obs}
        swapped = {}
        for k in obs:
            o = {**obs, k: frame[k]}
            swapped[k] = float(min(np.asarray(plan(o, generator=torch.Generator().manual_seed(s)))[:, 7].min()
                                   for s in range(samples)))
        rows.append((t, float(chunk[:, 7].min()), diff, swapped))
    probe.close()
    return rows


if __name__ == "__main__":
    import torch

    torch.set_num_threads(1)
    args = sys.argv[1:]
    if len(args) < 2:
        raise SystemExit(__doc__)
    task, seed, demo, plans, first = (args[2:3] or ["wipe-id"])[0], int((args[3:4] or [1000])[0]), \
        (args[4:5] or ["demo_0"])[0], int((args[5:6] or [5])[0]), int((args[6:7] or [0])[0])
    for t, width, diff, swapped in swap(args[0], args[1], task, seed, demo, plans, first):
        print(f"step {t:3d}: closed-loop chunk's min width {width:.3f} m; with the demonstration's "
              + ", ".join(f"{k} (max |diff| {diff[k]:.3g}) {swapped[k]:.3f}" for k in swapped))
