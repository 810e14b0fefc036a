"""After the seating: how hard does a trained policy press a plug it has seated, and does it keep it seated?

Prints, per seed, the first step seated (the task's success test true; -1: never), whether it is seated at the
horizon, and F_z over the steps after the first seating (median and minimum: pressing reads negative), against the
demonstrations' own figures (the expert stops 12-20 steps after seating; its F_z there is never below -9 N on
charger). It looks past the seating, so its episodes run to the horizon (the protocol before v3; the evaluation's
own episodes end once the seating has held for 0.5 s).

    phaforce-bench diag trace-seated --checkpoint runs/dp_charger/policy.pt --task charger --seeds 1000-1002
"""

import numpy as np

from phaforce_bench.app.diag.probe import add_probe_arguments, probe_from_args, write_rows


def add_arguments(p):
    add_probe_arguments(p, seeds="1000-1002")
    p.set_defaults(early_stop=False)  # what happens after the seating is the question


def seated_row(seed, ep):
    seated = np.array([bool(e["success"]) for e in ep.evaluations])
    fz = ep.signals["wrench"][:, 2]
    first = int(np.argmax(seated)) if seated.any() else -1
    after = fz[first:] if first >= 0 else np.zeros(0)
    return {"seed": seed, "first_seated": first, "seated_at_end": bool(seated[-1]),
            "F_z_median_after": float(np.median(after)) if len(after) else float("nan"),
            "F_z_min_after": float(after.min()) if len(after) else float("nan")}


def main(args):
    probe = probe_from_args(args)
    rows = []
    for seed in args.seeds:
        ep, _ = probe.episode(seed)
        r = seated_row(seed, ep)
        rows.append(r)
        print(f"seed {seed}: first seated at step {r['first_seated']}, seated at the end {r['seated_at_end']}, F_z "
              f"after seating median {r['F_z_median_after']:.1f} N, min {r['F_z_min_after']:.1f} N", flush=True)
    probe.close()
    pressed = [r for r in rows if r["first_seated"] >= 0]
    summary = None
    if pressed:
        summary = {"seated": len(pressed), "trials": len(rows), "kept": sum(r["seated_at_end"] for r in pressed),
                   "median_F_z_after": float(np.median([r["F_z_median_after"] for r in pressed]))}
        print(f"{probe.policy.name} on {args.task}: seated {summary['seated']}/{summary['trials']}, kept "
              f"{summary['kept']}; median over trials of the post-seating median F_z {summary['median_F_z_after']:.1f} N")
    write_rows(args, rows, summary=summary)
