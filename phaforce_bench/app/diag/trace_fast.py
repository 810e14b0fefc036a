"""Does the Fast corrector absorb a raised board? Per episode, over the steps the sponge presses the board
(F_n > 3 N): the median F_n, the median believed phase and contact probability, the Fast offset xi_t along the
TCP's z (the integrator of phaforce_bench/core/fast.py, bounded at 5 cm) and how often it is at its bound, and the
slow plan's command height against the demonstrations' (board_raise 0) for the same seed.

    phaforce-bench diag trace-fast --checkpoint results/cpu/runs/phaforce_wipe-id/policy.pt --task wipe-id \\
        --board-raise 0,0.02,0.04 --seeds 1000,1001
"""

import numpy as np

from phaforce_bench.app.diag.probe import add_board_raise_argument, add_probe_arguments, probe_from_args, write_rows
from phaforce_bench.app.diag.wiping import pressing
from phaforce_bench.core.fast import MAX_OFFSET_TRANSLATION


def add_arguments(p):
    add_probe_arguments(p, seeds="1000,1001")
    add_board_raise_argument(p)


def fast_row(spec, board_raise, seed, ep, rec):
    """The episode's pressing-step medians; only board_raise, seed, success and pressing_steps if it never presses."""
    force, pressed = pressing(ep)
    offset = np.array(rec["offset"])  # xi_t (6,), TCP frame: z is the tool axis, into the board
    belief = [b for b, p in zip(rec["phase_belief"], pressed) if p and b is not None]
    believed = np.array([spec.phase_names[int(np.argmax(b))] for b in belief]) if belief else np.array([])
    at_bound = np.linalg.norm(offset[:, :3], axis=1) >= 0.999 * MAX_OFFSET_TRANSLATION
    slow_z = np.array([a[2] for a in rec["slow_action"]])
    row = {"board_raise": board_raise, "seed": seed, "success": bool(ep.success), "pressing_steps": int(pressed.sum())}
    if pressed.any():
        row.update(F_n=float(np.median(force[pressed])),
                   wiping_belief=float(np.mean(believed == "wiping")) if len(believed) else float("nan"),
                   contact_prob=float(np.nanmedian(np.array(rec["contact_prob"], dtype=float)[pressed])),
                   xi_z_cm=float(np.median(offset[pressed, 2]) * 100),
                   at_bound=float(np.mean(at_bound[pressed])),
                   slow_z=float(np.median(slow_z[pressed])))
    return row


def main(args):
    probe = probe_from_args(args, "board_raise")
    print("| board_raise | seed | success | pressing steps | median F_n (N) | believed `wiping` | p_c | xi_z (cm) "
          "| at the 5 cm bound | slow plan z (m) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for r in args.board_raise:
        for seed in args.seeds:
            ep, rec = probe.episode(seed, board_raise=r)
            row = fast_row(probe.spec, r, seed, ep, rec)
            rows.append(row)
            if row["pressing_steps"] == 0:
                print(f"| {r} | {seed} | {row['success']} | 0 | - | - | - | - | - | - |")
                continue
            print(f"| {r} | {seed} | {row['success']} | {row['pressing_steps']} | {row['F_n']:.1f} | "
                  f"{row['wiping_belief']:.0%} | {row['contact_prob']:.2f} | {row['xi_z_cm']:+.2f} | "
                  f"{row['at_bound']:.0%} | {row['slow_z']:.3f} |", flush=True)
    probe.close()
    write_rows(args, rows)
