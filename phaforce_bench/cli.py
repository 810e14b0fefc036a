"""The `phaforce-bench` command line.

    phaforce-bench perf      [--out results/perf.json]
    phaforce-bench snapshot  [--out docs/images] [--size 256] [--env ContactRichEnv]

Later issues add collect, train, eval and run.
"""

import argparse
import datetime
import shlex
import sys
from pathlib import Path


def _cmd_perf(args):
    from phaforce_bench.io import atomic_write_json
    from phaforce_bench.machine import machine_description
    from phaforce_bench.perf import format_perf, run_perf

    results = run_perf(physics_steps=args.physics_steps, camera_steps=args.camera_steps, size=args.size)
    record = {
        "date": datetime.date.today().isoformat(),
        "command": "phaforce-bench " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
        "machine": machine_description(),
        "results": results,
    }
    print(f"{record['date']} | {record['machine']}\n`{record['command']}`\n")
    print(format_perf(results))
    if args.out:
        atomic_write_json(args.out, record)
        print(f"\nwrote {args.out}")


def _cmd_snapshot(args):
    import imageio.v3 as iio
    import numpy as np
    import robosuite

    import robosuite_tasks  # noqa: F401
    from robosuite_tasks.cameras import DEFAULT_CAMERAS

    env = robosuite.make(args.env, robots="Rizon4s", camera_size=args.size, camera_names=DEFAULT_CAMERAS)
    obs = env.reset(seed=args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = args.prefix or args.env
    for cam in DEFAULT_CAMERAS:
        iio.imwrite(out / f"{stem}_{cam}.png", obs[f"{cam}_image"])
    iio.imwrite(out / f"{stem}_cameras.png", np.concatenate([obs[f"{c}_image"] for c in DEFAULT_CAMERAS], axis=1))
    print(f"wrote {', '.join(f'{stem}_{c}.png' for c in DEFAULT_CAMERAS)} and {stem}_cameras.png to {out}/")
    env.close()


def build_parser():
    parser = argparse.ArgumentParser(prog="phaforce-bench", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("perf", help="measure simulation and rendering speed")
    p.add_argument("--physics-steps", type=int, default=960)
    p.add_argument("--camera-steps", type=int, default=240)
    p.add_argument("--size", type=int, default=84, help="camera image size in pixels")
    p.add_argument("--out", help="also write the figures as JSON here")
    p.set_defaults(func=_cmd_perf)

    p = sub.add_parser("snapshot", help="save one image from each camera")
    p.add_argument("--env", default="ContactRichEnv", help="robosuite environment name")
    p.add_argument("--out", default="docs/images")
    p.add_argument("--size", type=int, default=256)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--prefix", help="file name prefix (default: the env name)")
    p.set_defaults(func=_cmd_snapshot)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, FileNotFoundError) as e:
        # Bad input: say what was wrong, without a traceback from deep inside a library.
        print(f"phaforce-bench {args.command}: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
