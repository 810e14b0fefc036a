"""Contact and phase labels of a plug-in episode from the recorded wrench and TCP pose alone (numpy only)."""

import numpy as np

from phaforce_bench.lib.geometry import quat_to_mat
from robosuite_tasks.plug_in.constants import (
    CONTACT_OFF_N,
    CONTACT_ON_N,
    ENTRY_DEPTH,
    LIFT_OFF_HEIGHT,
    PHASES,
    PULL_OUT_RISE,
    SUCCESS_DEPTH_TOL,
)


def contact_labels(wrench, on=CONTACT_ON_N, off=CONTACT_OFF_N):
    """Contact (T,) int from the force magnitude with hysteresis."""
    force = np.linalg.norm(np.asarray(wrench, dtype=np.float64)[:, :3], axis=1)
    contact = np.zeros(len(force), dtype=np.int64)
    state = False
    for t, f in enumerate(force):
        state = f > off if state else f > on
        contact[t] = state
    return contact


def pin_depth(tcp_pose, geometry):
    """Pin tip depth below the socket entrance (T,), from the TCP pose and the true tool/socket geometry."""
    tcp_pose = np.asarray(tcp_pose, dtype=np.float64)
    rot = quat_to_mat(tcp_pose[:, 3:7])  # (T, 3, 3)
    tip = tcp_pose[:, :3] + rot @ np.asarray(geometry["pin_tip_tcp"])
    return geometry["socket_entrance"][2] - tip[:, 2]  # the socket stands level on the table


def label_plug_in(signals, geometry):
    """(contact (T,), phase (T,)) of a plug-in episode, from wrench and TCP pose only.

    approach until the first contact; then search while the pin tip is at or above the entrance
    (touching, or briefly lifting off in the chamfer); recovery when it is off the socket above the
    entrance after a contact (retreat, re-centre, descend again) or pulling out of the hole; insert
    once it is more than ENTRY_DEPTH below the entrance; done from the step it is within
    SUCCESS_DEPTH_TOL of full depth on. Contact: |F| with hysteresis (the payload is compensated).
    """
    contact = contact_labels(signals["wrench"])
    depth = pin_depth(signals["tcp_pose"], geometry)
    z = np.asarray(signals["tcp_pose"], dtype=np.float64)[:, 2]
    rising = np.zeros(len(z), dtype=bool)
    rising[2:] = z[2:] - z[:-2] > PULL_OUT_RISE
    full = geometry["full_depth"]
    approach, search, recovery = PHASES.index("approach"), PHASES.index("search"), PHASES.index("recovery")
    insert, done = PHASES.index("insert"), PHASES.index("done")
    phase = np.empty(len(contact), dtype=np.int64)
    current = approach
    for t in range(len(contact)):
        if current == done or depth[t] >= full - SUCCESS_DEPTH_TOL:
            current = done
        elif depth[t] > ENTRY_DEPTH:
            current = recovery if rising[t] else insert
        elif contact[t]:
            current = search
        elif current != approach and depth[t] < -LIFT_OFF_HEIGHT:
            current = recovery
        phase[t] = current
    return contact, phase
