"""Closed-loop wiping trace: where on the board is a trained policy when the wipe is (or should be) over?

Prints, per seed, the steps at which the sponge is first held, first pressed on the board (F_n > 3 N), half and
95 % of the cells are erased and the sponge is lifted after wiping (-1: never); the steps at which the sponge left the
grip for at least 0.5 s, with the TCP's and the sponge's heights there; how long the TCP stays just outside the board's
edge and how low it is there (diag.wiping.edge_crossing: a carry at the table's height stops against a raised board's
side); the steps at which the executed gripper command
flipped between closed and open (the expert flips once: it closes at the grasp and holds to the end); then, once a second
(24 steps), the sponge's centre in the board frame (cm), F_n and the erased fraction. The expert's zig-zag runs three lanes at board
x = -5, 0, +5 cm between y = +-4.5 cm and lifts at the end of the third (x = +5, y = +4.5).

Where the strokes are held back (diag.wiping.stroke_figures, over the pressing steps): the TCP's and the command's
speeds across the board, the command's lead on the TCP and its depth below it, F_n, and the share of stalled steps;
the trace carries the command's board-frame position and depth too. With --data, the same figures of the
demonstrations (the median over them) are printed first: a stall whose command runs ahead of the TCP is the contact
holding the sponge back; one whose command stalls with it is the policy's.

    phaforce-bench diag trace-wipe --checkpoint runs/dp_wipe-id/policy.pt --task wipe-id --seeds 1000 \
        [--data data/wipe-id.hdf5]
"""

import json

import numpy as np

from phaforce_bench.app.diag.probe import add_probe_arguments, check_file, probe_from_args, write_rows
from phaforce_bench.app.diag.wiping import (EDGE_BAND, Z, board_at_demo_height, board_frame, command_flips,
                                            edge_crossing, first, grip_losses, pressing, stroke_figures)
from phaforce_bench.lib.constants import CONTROL_FREQ, SUCCESS_HOLD_STEPS

STROKE_KEYS = ("tcp_speed_cm_s", "command_speed_cm_s", "command_lead_cm", "command_depth_cm", "F_n", "stalled_share")


def add_arguments(p):
    add_probe_arguments(p, seeds="1000,1001")
    p.add_argument("--data", metavar="HDF5", help="also the stroke figures of these demonstrations (the policy's own)")
    p.add_argument("--board-at-demo-height", action="store_true",
                   help="an intervention: over the board, the policy perceives the heights lowered by the board's "
                        "raise (the demonstrations' heights on a raised board)")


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
    tcp, cmd = ep.signals["tcp_pose"][:, :3], ep.actions[:, :3]
    xy = board_frame(tcp, g["board_pos"], g["board_yaw"]) * 100
    cmd_xy = board_frame(cmd, g["board_pos"], g["board_yaw"]) * 100
    trace = [{"t": t, "board_x_cm": float(xy[t, 0]), "board_y_cm": float(xy[t, 1]), "z": float(tcp[t, Z]),
              "command_x_cm": float(cmd_xy[t, 0]), "command_y_cm": float(cmd_xy[t, 1]),
              "command_depth_cm": float((tcp[t, Z] - cmd[t, Z]) * 100), "F_n": float(force[t]),
              "erased": float(erased[t])}
             for t in range(0, ep.length, CONTROL_FREQ)]
    tcp_z, sponge_z = ep.signals["tcp_pose"][:, Z], ep.signals["object_state"][:, Z]  # the sponge's pose leads it
    losses = [{"t": t, "tcp_z": float(tcp_z[t]), "sponge_z": float(sponge_z[t])}
              for t in grip_losses(held, SUCCESS_HOLD_STEPS)]
    edge_steps, edge_min_z = edge_crossing(tcp, g["board_pos"], g["board_yaw"], g["board_half_size"])
    return {"seed": seed, "success": bool(ep.success), "length": ep.length, "held_at": first(held),
            "pressed_at": pressed, "erased_50_at": first(erased >= 0.5), "erased_95_at": first(erased >= 0.95),
            "lifted_after_wiping_at": first(after), "grip_losses": losses,
            "edge": {"steps": edge_steps, "min_tcp_z": edge_min_z, "board_top_z": float(g["board_pos"][Z])},
            "gripper_flips": command_flips(ep.actions[:, 7], gripper_levels),
            "strokes": stroke_figures(tcp, cmd, force, 1.0 / CONTROL_FREQ), "trace": trace}


def demo_strokes(path):
    """The stroke figures of every demonstration in `path`, and their medians per figure."""
    import h5py

    from phaforce_bench.core.dataset import demo_keys

    demos, edges = [], []
    with h5py.File(path, "r") as f:
        for k in demo_keys(f):
            tcp, g = f[f"data/{k}/obs/tcp_pose"][:, :3], json.loads(f[f"data/{k}"].attrs["geometry"])
            demos.append(stroke_figures(tcp, f[f"data/{k}/actions"][:, :3], f[f"data/{k}/evaluate/normal_force"][:],
                                        1.0 / CONTROL_FREQ))
            edges.append(edge_crossing(tcp, g["board_pos"], g["board_yaw"], g["board_half_size"]))
    pressed, median = _median_strokes(demos)
    steps, low = np.array(edges, float).T
    return {"demos": len(demos), "pressed": pressed, "median": median,
            "edge": {"median_steps": float(np.median(steps)), "min_tcp_z": float(np.nanmin(low)),
                     "median_min_tcp_z": float(np.nanmedian(low))}}


def strokes_summary(rows):
    """Over a run's rows: the successes, and the median over the trials that press of each stroke figure."""
    pressed, median = _median_strokes([r["strokes"] for r in rows])
    return {"trials": len(rows), "successes": sum(bool(r["success"]) for r in rows), "pressed": pressed,
            "median": median}


def _median_strokes(figures):
    """(how many of `figures` (stroke_figures of episodes) press, {figure: its median over those}; {} if none)."""
    pressed = [f for f in figures if f["pressing_steps"]]
    return len(pressed), ({k: float(np.median([f[k] for f in pressed])) for k in STROKE_KEYS} if pressed else {})


def strokes_line(figures):
    """One line of stroke figures (stroke_figures, or the demonstrations' medians)."""
    if "F_n" not in figures:
        return "never presses"
    return (f"TCP {figures['tcp_speed_cm_s']:.1f} cm/s, command {figures['command_speed_cm_s']:.1f} cm/s, lead "
            f"{figures['command_lead_cm']:.1f} cm, depth {figures['command_depth_cm']:.1f} cm, F_n "
            f"{figures['F_n']:.1f} N, stalled {100 * figures['stalled_share']:.0f} %")


def main(args):
    demos = None
    if args.data:
        check_file(args.data, "--data")
        demos = demo_strokes(args.data)
        print(f"demonstrations ({demos['pressed']} of {demos['demos']} press), median strokes: "
              f"{strokes_line(demos['median'])}")
        e = demos["edge"]
        print(f"demonstrations at the board's edge: {e['median_steps']:.0f} steps (median), the TCP no lower than "
              f"{e['min_tcp_z']:.3f} m (median of the lowest {e['median_min_tcp_z']:.3f})")
    wrap = None
    if args.board_at_demo_height:
        from phaforce_bench.core.executor import ShiftedPerception

        def wrap(actor, env, spec):
            return ShiftedPerception(actor, board_at_demo_height(env, spec.gripper_held_below), spec.object_height_dims)
    probe = probe_from_args(args, wrap_actor=wrap)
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
        e = r["edge"]
        print(f"  at the board's edge (within {100 * EDGE_BAND:.0f} cm outside it): {e['steps']} steps, the TCP no "
              f"lower than {e['min_tcp_z']:.3f} m (the board's top: {e['board_top_z']:.3f} m)")
        print(f"  strokes (median over {r['strokes']['pressing_steps']} pressing steps): {strokes_line(r['strokes'])}")
        flips = r["gripper_flips"]
        print(f"  gripper command flips: {len(flips)}, at steps {flips[:20]}{' ...' if len(flips) > 20 else ''}")
        for s in r["trace"]:
            print(f"  t {s['t']:3d}: board-frame TCP ({s['board_x_cm']:6.1f}, {s['board_y_cm']:6.1f}) cm, "
                  f"z {s['z']:.3f}, command ({s['command_x_cm']:6.1f}, {s['command_y_cm']:6.1f}) cm, depth "
                  f"{s['command_depth_cm']:4.1f} cm, F_n {s['F_n']:5.1f} N, erased {s['erased']:.2f}")
    probe.close()
    summary = strokes_summary(rows)
    print(f"{summary['successes']}/{summary['trials']} successes; strokes, the median over the {summary['pressed']} "
          f"trials that press: {strokes_line(summary['median'])}")
    write_rows(args, rows, summary=summary, **({"demonstrations": demos} if demos else {}))
