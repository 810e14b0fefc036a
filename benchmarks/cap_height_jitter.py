#!/usr/bin/env python
"""An experiment beyond the paper: PhaForce whose contact-aware phase predictor (CAP) is trained with the board's
height jittered, so it cannot predict contact from the absolute height (phaforce-bench diag cap-cues: the cpu CAP
discounts contact on the raised Wipe-OOD board).

In the CAP stage only, each training sample's TCP height (proprio z) and sponge height (object-state z) are shifted
by one offset drawn uniformly from [-J, J] (a board J higher or lower moves both); the frames' force, the labels and
every other stage are the `cpu` recipe's. The method's own code and defaults are untouched: the stage's loss is
wrapped here.

usage: python benchmarks/cap_height_jitter.py OUT_DIR [J]   (J default 0.04 m; MUJOCO_GL=egl OMP_NUM_THREADS=1; ~25 min here)
then:  phaforce-bench eval --checkpoint OUT_DIR/policy.pt --task wipe-ood --trials 20 --seed 1000 --out ...
"""
import argparse
from pathlib import Path

import torch

from phaforce_bench.app.diag.wiping import Z  # the height's index in proprio and in the wiping object state
from phaforce_bench.methods.phaforce.modeling_phaforce import PhaForcePolicy
from phaforce_bench.app.train import train_method


def jittered_cap_stage(jitter):
    original = PhaForcePolicy.stage_loss

    def stage_loss(self, stage, batch):
        if stage != "cap":
            return original(self, stage, batch)
        obs = dict(batch["obs"])
        offset = (torch.rand(obs["proprio"].shape[0], 1, device=obs["proprio"].device) * 2 - 1) * jitter  # (B, 1)
        for key in ("proprio", "object_state"):
            shifted = obs[key].clone()
            shifted[..., Z] += offset
            obs[key] = shifted
        return original(self, stage, {**batch, "obs": obs})

    return stage_loss


def main(out, jitter=0.04):
    PhaForcePolicy.stage_loss = jittered_cap_stage(jitter)
    _, summary = train_method("phaforce", "data/wipe-id.hdf5", out, task="wipe-id", profile="cpu",
                              resume=(Path(out) / "train_state.pt").exists())  # continue a killed run
    print(summary)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", metavar="OUT_DIR", help="the run folder to train into (a killed run continues)")
    parser.add_argument("jitter", metavar="J", nargs="?", type=float, default=0.04,
                        help="the largest height offset, m (default 0.04)")
    args = parser.parse_args()
    main(args.out, args.jitter)
