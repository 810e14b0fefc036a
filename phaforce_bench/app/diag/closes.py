"""Rollout diagnostics: where a policy's episode departs from the demonstrations.

A behaviour-cloned policy that fails a grasping task often closes its gripper before it reaches the object
(see docs/methods/dp.md). `first_close` finds the first commanded close of an episode
or a demonstration, with the TCP position there, so a rollout on a demonstration's own seed can be held
against that demonstration: a close far from where the expert closed is a close in mid-air.
"""

from dataclasses import dataclass

import numpy as np

CLOSED_BELOW = 0.03  # m: a width command below this is a close (the tasks' open levels are 45-80 mm)


@dataclass(frozen=True)
class Close:
    step: int  # control step of the first width command below CLOSED_BELOW
    tcp_pos: np.ndarray  # (3,) TCP position at that step
    width_after: float  # measured gripper width `settle` steps later (m)


def first_close(width_commands, tcp_pose, gripper_width, settle=30, closed_below=CLOSED_BELOW):
    """The first close of an episode, or None if the gripper is never commanded closed.

    width_commands: (T,) commanded (executed) widths; tcp_pose: (T, >=3); gripper_width: (T,) or (T, 1)
    measured widths, all aligned per control step.
    """
    commands = np.asarray(width_commands, dtype=np.float64).reshape(-1)
    closed = np.flatnonzero(commands < closed_below)
    if len(closed) == 0:
        return None
    step = int(closed[0])
    width = np.asarray(gripper_width, dtype=np.float64).reshape(-1)
    return Close(step, np.asarray(tcp_pose, dtype=np.float64)[step, :3].copy(),
                 float(width[min(step + settle, len(width) - 1)]))


def demo_close(f, demo, **kwargs):
    """`first_close` of demonstration `demo` (e.g. "demo_0") of an open phaforce-bench HDF5 file."""
    g = f[f"data/{demo}"]
    return first_close(g["actions"][:, 7], g["obs/tcp_pose"][:], g["obs/gripper_width"][:], **kwargs)


def episode_close(episode, records, **kwargs):
    """`first_close` of an executor episode (`run_episode`'s Episode and per-step records)."""
    executed = np.array(records["executed_action"])[:, 7]
    return first_close(executed, episode.signals["tcp_pose"], episode.signals["gripper_width"], **kwargs)
