#!/usr/bin/env python
"""Does PhaForce's Slow planner read the absolute height as "the wipe is over"? (issue 23)

On wiping frames of the demonstrations (phase label `wiping` at the newest frame), plan chunks from the real frame
and from the same frame with every absolute height raised by H (the TCP's z, the sponge's z: core.data.shift_heights,
the raised board's view of an unchanged scene), 4 noise seeds each, and compare the chunk's highest planned point
above the TCP: a plan that ends the wipe rises. No environment: the frames come from the dataset.

usage: python benchmarks/slow_height_probe.py CHECKPOINT DATA [H (m), default the Wipe-OOD board raise] [DEMOS]
"""

import sys


def probe(checkpoint, data, raise_m, demos=8, frames=60, samples=4):
    """(median rise (m) real, share of lifting plans real, the same raised, the same of the demonstration's own
    chunk), over `frames` wiping frames of the first `demos` demonstrations."""
    import numpy as np
    import torch

    from phaforce_bench.app.diag.probe import demo_frames
    from phaforce_bench.core.data import shift_heights
    from phaforce_bench.core.policy import load_policy

    policy, _ = load_policy(checkpoint)
    ds = demo_frames(policy, data, [f"demo_{i}" for i in range(demos)], fields=("labels",))
    wiping = policy.task.phase_names.index("wiping")
    candidates = [i for i in range(len(ds)) if int(ds[i]["phase"].reshape(-1)[-1]) == wiping]
    chosen = sorted(np.random.default_rng(0).choice(candidates, size=min(frames, len(candidates)), replace=False))
    rises = []
    for i in chosen:
        item, row = ds[i], []
        for shift in (0.0, raise_m):
            obs = {k: v.clone() for k, v in item["obs"].items()}
            if shift:
                shift_heights(obs, shift, policy.task.object_height_dims)
            z_now, arrays = float(obs["proprio"][-1, 2]), {k: v.numpy() for k, v in obs.items()}
            row.append(np.mean([np.asarray(policy.plan(arrays, generator=torch.Generator().manual_seed(s)))[:, 2].max()
                                - z_now for s in range(samples)]))
        row.append(float(item["action"][:, 2].max() - item["obs"]["proprio"][-1, 2]))
        rises.append(row)
    r = np.array(rises)
    return len(r), [(float(np.median(r[:, k])), float(np.mean(r[:, k] > 0.01))) for k in range(3)]


if __name__ == "__main__":
    import torch

    from robosuite_tasks.wiping.constants import OOD_BOARD_RAISE

    torch.set_num_threads(1)
    args = sys.argv[1:]
    if len(args) < 2:
        raise SystemExit(__doc__)
    h = float(args[2]) if len(args) > 2 else OOD_BOARD_RAISE
    n, ((real, real_lift), (raised, raised_lift), (demo, demo_lift)) = probe(args[0], args[1], h,
                                                                            *(int(a) for a in args[3:4]))
    print(f"{n} wiping frames; the chunk's highest planned point above the TCP (median, cm) and the share of plans "
          f"rising more than 1 cm: real {100 * real:+.2f} ({real_lift:.0%}); heights +{100 * h:g} cm "
          f"{100 * raised:+.2f} ({raised_lift:.0%}); the demonstration's own chunk {100 * demo:+.2f} ({demo_lift:.0%})")
