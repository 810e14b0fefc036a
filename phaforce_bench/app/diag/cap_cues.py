"""What does PhaForce's contact-aware phase predictor (CAP) read to say "in contact"? Per episode, over the steps
the sponge presses the board (F_n > 3 N), CAP's contact probability p_t^c at the Fast rate on the real frame and on
the same frame edited two ways, the policy acting on the real one throughout:
  - "no force": the wrench history H_w replaced by zeros (free space);
  - "demo height": the TCP and sponge heights (proprio z, object-state sponge z) lowered by board_raise, i.e. where
    the same pose would be over the demonstrations' board.
If p_c falls with "no force" the force drives it; if it rises with "demo height" on a raised board, CAP keys on the
absolute height the demonstrations pressed at. State mode; a PhaForce checkpoint (or an ablation with CAP).

    phaforce-bench diag cap-cues --checkpoint CKPT --task wipe-id --board-raise 0.03 --seeds 1000-1019
"""

import numpy as np

from phaforce_bench.app.diag.probe import add_board_raise_argument, add_probe_arguments, probe_from_args, write_rows
from phaforce_bench.app.diag.wiping import Z, pressing
from phaforce_bench.core.policy.tensors import obs_tensors


def add_arguments(p):
    add_probe_arguments(p, seeds="1000,1002", checkpoint_help="a PhaForce checkpoint (policy.pt): its CAP is probed")
    add_board_raise_argument(p)


class CueProbe:
    """Per Fast-rate call, CAP's p_c on the real frame and the two edited ones: (real, no force, demo height);
    `board_raise` is how far the height edit lowers the frame."""

    def __init__(self, policy):
        if not hasattr(policy, "contact_and_phase"):
            raise ValueError(f"--checkpoint: a {policy.name!r} policy has no contact-aware phase predictor (CAP); "
                             "cap-cues needs a PhaForce checkpoint")
        self.policy, self.board_raise = policy, 0.0

    def p_contact(self, obs):
        visual, wrench, proprio = self.policy._frames(obs_tensors(obs))  # as PhaForcePolicy.correct reads it
        return float(self.policy.contact_and_phase(visual, wrench, proprio)[0][0])

    def __call__(self, obs, *args):
        no_force = {**obs, "wrench_hist": np.zeros_like(obs["wrench_hist"])}
        lowered = {k: np.array(v, copy=True) for k, v in obs.items()}
        lowered["proprio"][..., Z] -= self.board_raise
        lowered["object_state"][..., Z] -= self.board_raise
        return self.p_contact(obs), self.p_contact(no_force), self.p_contact(lowered)


def main(args):
    probe = probe_from_args(args, "board_raise")
    cues = CueProbe(probe.policy)
    probe.on_correct(cues)
    print("| board_raise | seed | pressing steps | median F_n (N) | p_c | p_c, no force | p_c, demo height |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for r in args.board_raise:
        cues.board_raise = r
        for seed in args.seeds:
            ep, _ = probe.episode(seed, board_raise=r)
            force, pressed = pressing(ep)  # one row per control step, as the evaluations
            row = {"board_raise": r, "seed": seed, "pressing_steps": int(pressed.sum())}
            rows.append(row)
            if not pressed.any():
                print(f"| {r} | {seed} | 0 | - | - | - | - |", flush=True)
                continue
            med = np.median(np.array(probe.steps)[pressed], axis=0)
            row.update(F_n=float(np.median(force[pressed])), contact_prob=float(med[0]),
                       contact_prob_no_force=float(med[1]), contact_prob_demo_height=float(med[2]))
            print(f"| {r} | {seed} | {int(pressed.sum())} | {np.median(force[pressed]):.1f} | {med[0]:.2f} | "
                  f"{med[1]:.2f} | {med[2]:.2f} |", flush=True)
    probe.close()
    write_rows(args, rows)
