"""Contact and phase labels of a DrawerOpening episode from recorded signals and the true geometry (numpy only)."""

import numpy as np

from robosuite_tasks.drawer.constants import (
    CLOSED_TOL,
    LABEL_CONTACT_FORCE,
    LABEL_GRASP_FORCE,
    LABEL_NEAR_HANDLE,
    LABEL_ON_AXIS,
    PHASES,
)


def label_drawer(signals, geometry):
    """(contact (T,), phase (T,)) of a drawer episode from recorded signals and the true geometry.

    pick until the gripper has closed on the handle (width near the bar's width, TCP at the handle's
    start position); unlock until the TCP has moved more than the detent travel along the drawer's
    axis from where it closed; pull until that displacement reaches the success opening; done after.
    Contact: closed on the handle (TCP on the drawer's axis line) with |F| > LABEL_GRASP_FORCE, or
    |F| > LABEL_CONTACT_FORCE.
    """
    wrench = np.asarray(signals["wrench"], dtype=np.float64)
    tcp = np.asarray(signals["tcp_pose"], dtype=np.float64)[:, :3]
    width = np.asarray(signals["gripper_width"], dtype=np.float64).reshape(len(tcp), -1)[:, 0]
    handle = np.asarray(geometry["handle_pos"], dtype=np.float64)
    axis = np.asarray(geometry["drawer_axis"], dtype=np.float64)
    bar = float(geometry["handle_width"])
    rel = tcp - handle
    along = rel @ axis
    off_axis = np.linalg.norm(rel - along[:, None] * axis, axis=1)
    closed = (width <= bar + CLOSED_TOL) & (width >= 0.5 * bar)  # not closed on nothing
    at_handle = closed & (np.linalg.norm(rel, axis=1) < LABEL_NEAR_HANDLE)
    force = np.linalg.norm(wrench[:, :3], axis=1)
    holding = closed & (off_axis < LABEL_ON_AXIS)
    contact = ((holding & (force > LABEL_GRASP_FORCE)) | (force > LABEL_CONTACT_FORCE)).astype(np.int64)
    T = len(tcp)
    phase = np.full(T, PHASES.index("pick"), dtype=np.int64)
    grasp = np.flatnonzero(at_handle)
    if grasp.size == 0:
        return contact, phase
    t_grasp = int(grasp[0])
    moved = (tcp - tcp[t_grasp]) @ axis  # TCP displacement along the opening direction since the grasp

    def first(mask, start):
        idx = np.flatnonzero(mask[start:])
        return start + int(idx[0]) if idx.size else T

    t_unlocked = first(moved > float(geometry["detent_travel"]), t_grasp)
    t_open = first(moved >= float(geometry["success_opening"]), t_unlocked)
    phase[t_grasp:t_unlocked] = PHASES.index("unlock")
    phase[t_unlocked:t_open] = PHASES.index("pull")
    phase[t_open:] = PHASES.index("done")
    return contact, phase
