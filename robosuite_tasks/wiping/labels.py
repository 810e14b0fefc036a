"""Contact and phase labels of a wiping episode from recorded signals and the task geometry (numpy only)."""

import numpy as np

from robosuite_tasks.wiping.constants import (
    LABEL_BOARD_MARGIN,
    LABEL_CONTACT_FORCE,
    LABEL_GRASP_WIDTH_TOL,
    LABEL_MAX_DROPOUT,
    LIFT_HEIGHT,
    PHASES,
)


def _segments(mask):
    """(start, stop) index pairs of the runs of True in a boolean array."""
    padded = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[::2], edges[1::2]))


def label_wiping(signals, geometry):
    """Contact and phase labels of a wiping episode from recorded signals and the task geometry only.

    contact: the sponge presses on the board: -F_z > 2 N while the TCP is over the board (its x-y in the
    board frame within the plate, 2 cm margin). Phase: `pick` until the gripper has closed to about the
    sponge's width (within -20 / +5 mm) with the TCP 3 cm above the sponge's resting centre; then
    `approach`; `wiping` over each stretch of contact, bridging dropouts shorter than 1 s; `done` after
    the last contact ends (a longer dropout followed by new contact is a re-approach).

    Args:
        signals: wrench (T, 6), tcp_pose (T, 7), gripper_width (T, 1).
        geometry: the episode's `task_geometry()` dict.
    Returns:
        contact (T,) int in {0, 1}, phase (T,) int indices into PHASES ("pick", "approach", "wiping", "done").
    """
    wrench = np.asarray(signals["wrench"], dtype=np.float64)
    tcp = np.asarray(signals["tcp_pose"], dtype=np.float64)
    width = np.asarray(signals["gripper_width"], dtype=np.float64).reshape(-1)
    T = len(wrench)
    c, s = np.cos(geometry["board_yaw"]), np.sin(geometry["board_yaw"])
    d = tcp[:, :2] - np.asarray(geometry["board_pos"][:2])
    local = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
    over_board = np.all(np.abs(local) <= np.asarray(geometry["board_half_size"]) + LABEL_BOARD_MARGIN, axis=1)
    contact = (-wrench[:, 2] > LABEL_CONTACT_FORCE) & over_board

    sponge_width = 2.0 * geometry["sponge_half_size"][1]
    grasped = (width > sponge_width - LABEL_GRASP_WIDTH_TOL[0]) & (width < sponge_width + LABEL_GRASP_WIDTH_TOL[1])
    lifted = tcp[:, 2] >= geometry["sponge_pos"][2] + LIFT_HEIGHT
    phase = np.full(T, PHASES.index("pick"), dtype=np.int64)
    picked = np.flatnonzero(grasped & lifted)
    if len(picked) == 0:
        return contact.astype(np.int64), phase
    t0 = picked[0]
    phase[t0:] = PHASES.index("approach")
    # Contact stretches after the pick, merged across short dropouts.
    merged = []
    for start, stop in _segments(contact[t0:]):
        start, stop = start + t0, stop + t0
        if merged and start - merged[-1][1] <= LABEL_MAX_DROPOUT:
            merged[-1] = (merged[-1][0], stop)
        else:
            merged.append((start, stop))
    for start, stop in merged:
        phase[start:stop] = PHASES.index("wiping")
    if merged:
        phase[merged[-1][1]:] = PHASES.index("done")
    return contact.astype(np.int64), phase
