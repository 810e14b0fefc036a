"""Does the Fast corrector absorb a raised board? Per episode, over the steps the sponge presses the board
(F_n > 3 N): the median F_n, the median believed phase and contact probability, the Fast offset xi_t along the
TCP's z (the integrator of phaforce_bench/core/fast.py, bounded at 5 cm) and how often it is at its bound, and the
slow plan's command height against the demonstrations' (board_raise 0) for the same seed. `--steps 440-560`
also prints every 4th control step of that window: F_n, p_c, the believed phase, Fast's residual delta_xi_z, the
integrated offset xi_z and the heights of the slow plan's command and of the TCP, where a wipe's contact is lost.

    phaforce-bench diag trace-fast --checkpoint results/cpu/runs/phaforce_wipe-id/policy.pt --task wipe-id \\
        --board-raise 0,0.02,0.04 --seeds 1000,1001 [--steps 440-560]
"""

import numpy as np

from phaforce_bench.app.diag.probe import add_board_raise_argument, add_probe_arguments, probe_from_args, write_rows
from phaforce_bench.app.diag.wiping import pressing
from phaforce_bench.core.fast import MAX_OFFSET_TRANSLATION


STEP_EVERY = 4  # control steps between printed rows of --steps: one per plan (f_c / f_s)


def add_arguments(p):
    from phaforce_bench.app.diag.probe import seed_list

    add_probe_arguments(p, seeds="1000,1001")
    add_board_raise_argument(p)
    p.add_argument("--steps", type=seed_list, metavar="START-END",
                   help="also the per-step trace of this window of control steps (every 4th), e.g. 440-560")


def step_rows(spec, ep, rec, steps):
    """Every STEP_EVERY-th step of `steps` within the episode: F_n, p_c, believed phase, delta_xi_z and xi_z (mm),
    and the heights (m) of the slow plan's command and of the TCP: whether a lost contact is Slow lifting or Fast
    withdrawing."""
    force, _ = pressing(ep)
    rows = []
    for t in [s for s in steps if s < ep.length][::STEP_EVERY]:
        belief, xi, dxi = rec["phase_belief"][t], rec["offset"][t], rec["delta_xi"][t]
        rows.append({"t": int(t), "F_n": float(force[t]), "contact_prob": rec["contact_prob"][t],
                     "believed": spec.phase_names[int(np.argmax(belief))] if belief is not None else None,
                     "delta_xi_z_mm": 1000 * float(dxi[2]), "xi_z_mm": 1000 * float(xi[2]) if xi is not None else None,
                     "slow_z": float(rec["slow_action"][t][2]), "tcp_z": float(ep.signals["tcp_pose"][t, 2])})
    return rows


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
            if args.steps:
                row["steps"] = step_rows(probe.spec, ep, rec, args.steps)
            if row["pressing_steps"] == 0:
                print(f"| {r} | {seed} | {row['success']} | 0 | - | - | - | - | - | - |")
                continue
            print(f"| {r} | {seed} | {row['success']} | {row['pressing_steps']} | {row['F_n']:.1f} | "
                  f"{row['wiping_belief']:.0%} | {row['contact_prob']:.2f} | {row['xi_z_cm']:+.2f} | "
                  f"{row['at_bound']:.0%} | {row['slow_z']:.3f} |", flush=True)
    for row in rows:
        for s in row.get("steps", []):
            p_c = "-" if s["contact_prob"] is None else f"{s['contact_prob']:.2f}"
            xi = "-" if s["xi_z_mm"] is None else f"{s['xi_z_mm']:+.2f}"
            print(f"  board_raise {row['board_raise']} seed {row['seed']} t {s['t']:4d}: F_n {s['F_n']:5.1f} N, p_c "
                  f"{p_c}, believed {s['believed']}, delta_xi_z {s['delta_xi_z_mm']:+.2f} mm, xi_z {xi} mm, "
                  f"slow plan z {s['slow_z']:.3f} m, TCP z {s['tcp_z']:.3f} m")
    probe.close()
    write_rows(args, rows)
