"""Open-loop gripper check: the width a policy's chunks command on its demonstrations' own observations.

For each demo and step t, samples chunks from the demo's observation at t (one per noise seed) and prints the
smallest commanded width of each beside the demo's own. A policy that commands a close on the training data's own
approach frames fails before any closed-loop feedback is involved. No environment: the frames come from the dataset.

    phaforce-bench diag openloop-gripper --checkpoint runs/dp_drawer/policy.pt --data data/drawer.hdf5 \\
        [--demos demo_0 demo_3] [--steps 0 4 8 16 40 70] [--samples 8] [--inference-steps N]
"""

import numpy as np

from phaforce_bench.app.diag.probe import add_out_argument, check_file, check_out, demo_frames, write_rows
from phaforce_bench.app.options import COUNT, NON_NEGATIVE


def add_arguments(p):
    p.add_argument("--checkpoint", required=True, metavar="PATH", help="the policy checkpoint (policy.pt)")
    p.add_argument("--data", required=True, metavar="HDF5", help="the demonstrations the policy was trained on")
    p.add_argument("--demos", nargs="+", default=["demo_0", "demo_3"], help="demonstrations to read (default "
                                                                           "demo_0 demo_3)")
    p.add_argument("--steps", nargs="+", type=NON_NEGATIVE, default=[0, 4, 8, 16, 40, 70],
                   help="control steps of each demonstration to plan from (default 0 4 8 16 40 70)")
    p.add_argument("--samples", type=COUNT, default=8, help="chunks sampled per frame, noise seeds 0..N-1 (default 8)")
    p.add_argument("--inference-steps", type=COUNT, help="DDIM steps (default: the policy's)")
    add_out_argument(p)


def main(args):
    import torch

    from phaforce_bench.core.policy import load_policy

    check_file(args.data, "--data")
    check_out(args)
    policy, _ = load_policy(args.checkpoint)
    if args.inference_steps:
        policy.head.inference_steps = args.inference_steps
    ds = demo_frames(policy, args.data, args.demos)
    rows = []
    for demo_pos, demo in enumerate(ds.demos):
        idx = np.flatnonzero(ds.index[:, 0] == demo_pos)
        for t in args.steps:
            item = ds[idx[min(t, len(idx) - 1)]]
            obs = {k: v.numpy() for k, v in item["obs"].items()}
            mins = [np.asarray(policy.plan(obs, generator=torch.Generator().manual_seed(s)))[:, 7].min()
                    for s in range(args.samples)]
            demo_min = item["action"].numpy()[:, -1].min()
            rows.append({"demo": demo, "t": t, "demo_width_min": float(demo_min),
                         "sampled_width_min": [float(m) for m in mins]})
            print(f"{demo} t={t:3d}: demo width command min {demo_min:.3f} m; "
                  f"sampled chunks' min {np.round(mins, 3)}")
    write_rows(args, rows)
