"""Closed-loop gripper trace: when does a trained policy first command a close, vs the experts in its dataset?

Prints, per seed, the first control step whose executed width command is < 3 cm, the TCP z there, the measured
width 30 steps later, and success; on a seed that is also a demonstration's (the dataset's seeds), how far
that close is from the demonstration's own (a close far from it is a close in mid-air); then the first two
demos of the dataset. (The project's copy of ../shared/tools/trace-gripper.py, on phaforce_bench.app.diag.closes.)

    phaforce-bench diag trace-gripper --checkpoint runs/dp_drawer/policy.pt --task drawer --data data/drawer.hdf5 \\
        --seeds 0,1,1000
"""

import numpy as np

from phaforce_bench.app.diag.closes import demo_close, episode_close
from phaforce_bench.app.diag.probe import add_probe_arguments, check_file, probe_from_args, write_rows


def add_arguments(p):
    add_probe_arguments(p, seeds="1000,1001")
    p.add_argument("--data", required=True, metavar="HDF5", help="the demonstrations the policy was trained on")


def demo_of_seed(f, seed):
    """The name of the demonstration recorded with `seed`, or None."""
    for name in f["data"]:
        if int(f[f"data/{name}"].attrs.get("seed", -1)) == seed:
            return name
    return None


def _close(c):
    return None if c is None else {"step": c.step, "tcp_pos": c.tcp_pos.tolist(), "width_after": c.width_after}


def main(args):
    import h5py

    check_file(args.data, "--data")
    probe = probe_from_args(args)
    rows, experts = [], []
    with h5py.File(args.data, "r") as f:
        for s in args.seeds:
            ep, rec = probe.episode(s)
            close = episode_close(ep, rec)
            row = {"seed": s, "success": bool(ep.success), "close": _close(close)}
            rows.append(row)
            if close is None:
                print(f"policy seed {s}: never commands a close, success {ep.success}")
                continue
            line = (f"policy seed {s}: first close cmd at step {close.step}, tcp z {close.tcp_pos[2]:.3f}, "
                    f"width 30 steps later {close.width_after:.3f}, success {ep.success}")
            demo = demo_of_seed(f, s)
            if demo is not None:
                ref = demo_close(f, demo)
                row.update(demo=demo, demo_close=_close(ref))
                if ref is not None:
                    row["distance_mm"] = float(1000 * np.linalg.norm(close.tcp_pos - ref.tcp_pos))
                    line += f"; {demo} (same seed) closes at step {ref.step}, {row['distance_mm']:.0f} mm away"
            print(line)
        for d in ("demo_0", "demo_1"):
            if f"data/{d}" not in f:
                continue
            ref = demo_close(f, d)
            experts.append({"demo": d, "close": _close(ref)})
            if ref is None:
                print(f"expert {d}: never commands a close")
                continue
            print(f"expert {d}: first close at step {ref.step}, tcp z {ref.tcp_pos[2]:.3f}, "
                  f"width 30 steps later {ref.width_after:.3f}")
    probe.close()
    write_rows(args, rows, experts=experts)
