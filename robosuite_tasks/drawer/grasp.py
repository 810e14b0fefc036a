"""The horizontal grasp frame of DrawerOpening (numpy only): the env's start pose and the expert's grasp."""

import numpy as np

from phaforce_bench.lib.geometry import mat_to_quat


def grasp_quat(yaw):
    """TCP orientation (xyzw) of the horizontal grasp facing a cabinet of yaw `yaw`.

    z_TCP points into the drawer front (x of the cabinet frame), x_TCP down, y_TCP = z x x, so the
    fingers close horizontally across the vertical bar. (x_TCP down keeps the wrist above the TCP;
    with x_TCP up the wrist links brush the table.)
    """
    z = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    x = np.array([0.0, 0.0, -1.0])
    return mat_to_quat(np.stack((x, np.cross(z, x), z), axis=1))
