"""Drive the Rizon 4s to three TCP poses, press on the table, and print the wrench.

    python examples/drive_and_press.py [--stiffness-z 1000] [--depth 0.01]

Shows the control stack end to end: 8-D absolute actions at f_c = 24 Hz, the impedance controller,
and the flange F/T reading in the TCP frame (pressing reads F_z = -F_n, and in steady state
F_n = K_z * (z_tcp - z_target)).
"""

import argparse

import numpy as np
import robosuite

import robosuite_tasks  # noqa: F401  (registers Rizon4s and ContactRichEnv)
from phaforce_bench.lib.geometry import axis_angle_to_quat, quat_multiply

TABLE_TOP_Z = 0.8
FINGERTIP_BELOW_TCP = 0.006


def move(env, pos, quat, width, seconds):
    """Interpolate to the pose over `seconds`, then hold for 1 s; returns the last observation."""
    start, _ = env.tcp_pose()
    n = int(seconds * env.control_freq)
    for s in np.linspace(0, 1, n):
        obs, *_ = env.step(np.concatenate((start + s * (pos - start), quat, [width])))
    for _ in range(env.control_freq):
        obs, *_ = env.step(np.concatenate((pos, quat, [width])))
    return obs


def fmt(v):
    return "[" + " ".join(f"{x:+7.3f}" for x in v) + "]"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--stiffness-z", type=float, default=1000.0, help="K_z in N/m (TCP frame)")
    parser.add_argument("--depth", type=float, default=0.01, help="target depth below the surface, m")
    args = parser.parse_args()

    stiffness = (1000.0, 1000.0, args.stiffness_z, 60.0, 60.0, 60.0)
    env = robosuite.make("ContactRichEnv", robots="Rizon4s", camera_names=(), stiffness=stiffness, horizon=2000)
    env.reset(seed=0)
    home_pos, down = env.tcp_pose()
    poses = [
        ("left, raised", home_pos + [0.05, 0.12, 0.05], down),
        ("right, yawed 30 deg", home_pos + [0.10, -0.12, -0.05], quat_multiply(down, axis_angle_to_quat([0, 0, np.pi / 6]))),
        ("centre, tilted 15 deg", home_pos + [0.15, 0.0, 0.0], quat_multiply(down, axis_angle_to_quat([np.pi / 12, 0, 0]))),
    ]
    print("pose                    | position error (mm) | wrench F (N), tau (N m) in the TCP frame")
    for name, pos, quat in poses:
        obs = move(env, np.asarray(pos), quat, 0.06, 1.5)
        err = 1000 * np.linalg.norm(env.tcp_pose()[0] - pos)
        print(f"{name:23s} | {err:19.2f} | {fmt(obs['wrench'])}")

    # Press: close the gripper, lower the fingertips onto the table, then `depth` further.
    above = np.array([home_pos[0] + 0.1, 0.0, TABLE_TOP_Z + 0.05])
    move(env, above, down, 0.0, 1.5)
    z_target = TABLE_TOP_Z + FINGERTIP_BELOW_TCP - args.depth
    obs = move(env, np.array([above[0], above[1], z_target]), down, 0.0, 2.0)
    z_tcp = env.tcp_pose()[0][2]
    print(f"\npress {1000 * args.depth:.0f} mm into the table (K_z = {args.stiffness_z:.0f} N/m):")
    print(f"  wrench               {fmt(obs['wrench'])}")
    print(f"  F_z = {obs['wrench'][2]:+.2f} N  (paper convention F_z = -F_n: pressing reads negative)")
    print(f"  K_z * (z_tcp - z_target) = {args.stiffness_z * (z_tcp - z_target):.2f} N")
    env.close()


if __name__ == "__main__":
    main()
