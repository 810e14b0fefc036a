"""Resident memory across many episodes in one process: does a long evaluation leak?

    python benchmarks/memory.py --env Wiping --state-episodes 100 --image-episodes 30

Each mode builds one env, runs `--warmup` episodes (first-use allocations: render buffers, caches),
then measures RSS (VmRSS of /proc/self/status, after gc) before and after the timed episodes. An
episode is `reset(seed=i)` plus `steps` control steps of a small circular TCP motion about the start
pose. Prints one JSON object: per mode, the episodes, steps, RSS before/after and the growth in MB.
"""

import argparse
import gc
import json
import os
import resource
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import robosuite  # noqa: E402

import robosuite_tasks  # noqa: E402,F401  (registers the envs)


def rss_mb():
    """Current resident set size in MB (VmRSS), after a garbage collection."""
    gc.collect()
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status (Linux only)")


def episode(env, seed, steps):
    env.reset(seed=seed)
    pos, quat = env.tcp_pose()
    width = env.gripper_width()
    for t in range(steps):
        phase = 2 * np.pi * t / max(steps, 1)
        target = pos + 0.01 * np.array([np.cos(phase) - 1.0, np.sin(phase), 0.0])
        _, _, done, _ = env.step(np.concatenate((target, quat, [width])))
        if done:
            break


def measure(env_name, obs_mode, episodes, steps, warmup, camera_size):
    kwargs = {"camera_size": camera_size} if obs_mode == "image" else {}
    env = robosuite.make(env_name, robots="Rizon4s", obs_mode=obs_mode, ignore_done=True, **kwargs)
    for i in range(warmup):
        episode(env, 10_000 + i, steps)
    before = rss_mb()
    t0 = time.perf_counter()
    for i in range(episodes):
        episode(env, i, steps)
    seconds = time.perf_counter() - t0
    after = rss_mb()
    env.close()
    return {"obs_mode": obs_mode, "episodes": episodes, "steps": steps, "warmup_episodes": warmup,
            "cameras": list(env.public_camera_names), "camera_size": camera_size if obs_mode == "image" else None,
            "rss_before_mb": round(before, 2), "rss_after_mb": round(after, 2),
            "rss_growth_mb": round(after - before, 2), "seconds": round(seconds, 1)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Wiping", help="robosuite env name (default Wiping)")
    p.add_argument("--state-episodes", type=int, default=100)
    p.add_argument("--state-steps", type=int, default=60)
    p.add_argument("--image-episodes", type=int, default=30)
    p.add_argument("--image-steps", type=int, default=30)
    p.add_argument("--camera-size", type=int, default=84)
    p.add_argument("--warmup", type=int, default=3, help="episodes run before the first measurement")
    args = p.parse_args(argv)
    results = {"env": args.env, "python": sys.version.split()[0], "modes": []}
    for mode, n, steps in (("state", args.state_episodes, args.state_steps),
                           ("image", args.image_episodes, args.image_steps)):
        if n > 0:
            results["modes"].append(measure(args.env, mode, n, steps, args.warmup, args.camera_size))
    results["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 2)
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
