"""`phaforce-bench snapshot`: one image from each camera of an environment (the README's pictures)."""

from pathlib import Path

from phaforce_bench.app.options import SEED, int_at_least


def add_arguments(p):
    p.add_argument("--env", default="ContactRichEnv", help="robosuite environment name")
    p.add_argument("--out", default="docs/images")
    p.add_argument("--size", type=int_at_least(8), default=256)
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--prefix", help="file name prefix (default: the env name)")


def main(args):
    import imageio.v3 as iio
    import numpy as np
    import robosuite

    from phaforce_bench.core.registry import load_environments
    from phaforce_bench.lib.constants import DEFAULT_CAMERAS

    load_environments()  # registers the tasks' environments (and the robot, the base scene) with robosuite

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
