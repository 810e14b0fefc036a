"""Closed-loop wiping trace: where on the board is a trained policy when the wipe is (or should be) over?

Prints, per seed, the steps at which the sponge is first held, first pressed on the board (F_n > 3 N), half and
95 % of the cells are erased and the sponge is lifted after wiping (-1: never); the steps at which the sponge left the
grip for at least 0.5 s, with the TCP's and the sponge's heights there; the steps at which the executed gripper command
flipped between closed and open (the expert flips once: it closes at the grasp and holds to the end); then, once a second
(24 steps), the sponge's centre in the board frame (cm), F_n and the erased fraction. The expert's zig-zag runs three lanes at board
x = -5, 0, +5 cm between y = +-4.5 cm and lifts at the end of the third (x = +5, y = +4.5).

    phaforce-bench diag trace-wipe --checkpoint runs/dp_wipe-id/policy.pt --task wipe-id --seeds 1000
"""

import numpy as np

from phaforce_bench.app.diag.probe import add_probe_arguments, probe_from_args, write_rows
from phaforce_bench.app.diag.wiping import Z, board_frame, command_flips, first, grip_losses, pressing
from phaforce_bench.lib.constants import CONTROL_FREQ, SUCCESS_HOLD_STEPS


def add_arguments(p):
    add_probe_arguments(p, seeds="1000,1001")


def wipe_row(seed, ep, gripper_levels):
    """The seed's milestones (steps, -1 if never), grip losses, gripper command flips and once-a-second trace."""
    ev = ep.evaluations
    held = np.array([e["sponge_grasped"] for e in ev])
    force, pressing_steps = pressing(ep)
    erased = np.array([e["erased_fraction"] for e in ev])
    lifted = np.array([e["sponge_lifted"] for e in ev])
    pressed = first(pressing_steps)
    after = lifted & (np.arange(len(ev)) > max(pressed, 0)) if pressed >= 0 else np.zeros(len(ev), bool)
    g = ep.geometry
    xy = board_frame(ep.signals["tcp_pose"], g["board_pos"], g["board_yaw"]) * 100
    trace = [{"t": t, "board_x_cm": float(xy[t, 0]), "board_y_cm": float(xy[t, 1]),
              "z": float(ep.signals["tcp_pose"][t, 2]), "F_n": float(force[t]), "erased": float(erased[t])}
             for t in range(0, ep.length, CONTROL_FREQ)]
    tcp_z, sponge_z = ep.signals["tcp_pose"][:, Z], ep.signals["object_state"][:, Z]  # the sponge's pose leads it
    losses = [{"t": t, "tcp_z": float(tcp_z[t]), "sponge_z": float(sponge_z[t])}
              for t in grip_losses(held, SUCCESS_HOLD_STEPS)]
    return {"seed": seed, "success": bool(ep.success), "length": ep.length, "held_at": first(held),
            "pressed_at": pressed, "erased_50_at": first(erased >= 0.5), "erased_95_at": first(erased >= 0.95),
            "lifted_after_wiping_at": first(after), "grip_losses": losses,
            "gripper_flips": command_flips(ep.actions[:, 7], gripper_levels), "trace": trace}


def main(args):
    probe = probe_from_args(args)
    rows = []
    for seed in args.seeds:
        ep, _ = probe.episode(seed)
        r = wipe_row(seed, ep, probe.spec.gripper_levels)
        rows.append(r)
        print(f"seed {seed}: success {r['success']}, length {r['length']}; held at {r['held_at']}, pressed at "
              f"{r['pressed_at']}, 50 % erased at {r['erased_50_at']}, 95 % at {r['erased_95_at']}, "
              f"lifted after wiping at {r['lifted_after_wiping_at']}")
        for loss in r["grip_losses"]:
            print(f"  the sponge left the grip at step {loss['t']}: TCP z {loss['tcp_z']:.3f}, sponge z "
                  f"{loss['sponge_z']:.3f}")
        flips = r["gripper_flips"]
        print(f"  gripper command flips: {len(flips)}, at steps {flips[:20]}{' ...' if len(flips) > 20 else ''}")
        for s in r["trace"]:
            print(f"  t {s['t']:3d}: board-frame TCP ({s['board_x_cm']:6.1f}, {s['board_y_cm']:6.1f}) cm, "
                  f"z {s['z']:.3f}, F_n {s['F_n']:5.1f} N, erased {s['erased']:.2f}")
    probe.close()
    write_rows(args, rows)
