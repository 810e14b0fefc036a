"""What the wiping diagnostics share: the one definition of a pressing step, the height index, the board frame, the
grip's losses and the gripper command's flips."""

import numpy as np

from phaforce_bench.core.data import Z  # the height in proprio (TCP position first); the sponge's too, in its state
from robosuite_tasks.wiping.metrics import PRESSED_FORCE  # N: the sponge pressing the board (the erase threshold)


def pressing(episode):
    """(F_n (T,), the steps the sponge presses the board (T,) bool) of an episode."""
    force = np.array([e["normal_force"] for e in episode.evaluations])
    return force, force > PRESSED_FORCE


def first(flags):
    """The first step where `flags` is true, or -1."""
    idx = np.flatnonzero(flags)
    return int(idx[0]) if len(idx) else -1


def grip_losses(held, lasting):
    """The steps at which a held object leaves the grip and stays out of it for at least `lasting` steps: `held`
    (T,) bool goes from true to false there and is false for the next `lasting` steps (episode end included)."""
    held = np.asarray(held, dtype=bool)
    return [int(t) for t in np.flatnonzero(held[:-1] & ~held[1:]) + 1 if not held[t:t + lasting].any()]


def command_flips(widths, levels):
    """The steps at which the executed gripper command crosses between closed and open: the midpoint of the task's
    gripper levels (TaskSpec.gripper_levels) splits the two. A policy whose samples hop between the two modes from
    one chunk to the next flips many times where the expert flips once (it closes at the grasp and holds to the end)."""
    closed = np.asarray(widths) < (min(levels) + max(levels)) / 2
    return [int(t) for t in np.flatnonzero(closed[1:] != closed[:-1]) + 1]


def board_frame(points, board_pos, board_yaw):
    """(T, 2) x y of `points` (T, >=2) in the board's frame (its centre, its yaw)."""
    c, s = np.cos(board_yaw), np.sin(board_yaw)
    d = np.asarray(points)[:, :2] - np.asarray(board_pos)[:2]
    return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
