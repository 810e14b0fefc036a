"""MJCF object of DrawerOpening: a fixed cabinet with one drawer on a slide joint and a vertical bar handle."""

import xml.etree.ElementTree as ET

import numpy as np
from robosuite.models.objects import MujocoGeneratedObject

from robosuite_tasks.drawer.constants import (
    BREAKAWAY_FORCE_RANGE,
    CABINET_HALF_DEPTH,
    CABINET_HALF_WIDTH,
    CABINET_HEIGHT,
    CABINET_RGBA,
    CABINET_WALL,
    DRAWER_BOX_HALF_DEPTH,
    DRAWER_BOX_HALF_WIDTH,
    DRAWER_BOX_HEIGHT,
    DRAWER_BOX_WALL,
    DRAWER_DAMPING,
    DRAWER_FRONT_HALF_SIZE,
    DRAWER_MASS,
    DRAWER_RGBA,
    DRAWER_TRAVEL,
    FRICTION_SOLIMP,
    FRICTION_SOLREF,
    HANDLE_HALF_SIZE,
    HANDLE_HEIGHT,
    HANDLE_POST_HALF,
    HANDLE_POST_Z,
    HANDLE_RGBA,
    HANDLE_STANDOFF,
)


def mjcf_floats(values):
    """An MJCF attribute string of numbers ("%.6g" each)."""
    return " ".join(f"{float(v):.6g}" for v in np.atleast_1d(values))


def _box(parent, name, pos, size, rgba, **extra):
    """A collision box and its visual twin (robosuite renders only group 1)."""
    # contype 0 / conaffinity 1: touched by the robot (contype 1), never by the cabinet or drawer
    # themselves, so the slide joint alone guides the drawer.
    common = dict(type="box", pos=mjcf_floats(pos), size=mjcf_floats(size))
    ET.SubElement(parent, "geom", name=name, rgba=mjcf_floats(rgba), contype="0", conaffinity="1", group="0",
                  **common, **extra)
    ET.SubElement(parent, "geom", name=name + "_vis", rgba=mjcf_floats(rgba), contype="0", conaffinity="0",
                  group="1", mass="0", **common)


class CabinetObject(MujocoGeneratedObject):
    """A fixed cabinet (carcass of boxes) with one drawer on a slide joint and a vertical bar handle.

    Root body frame = the cabinet frame C (see drawer/constants.py). The drawer body is a child of
    the root with a slide joint along -x_C (its qpos is the opening in metres).
    """

    def __init__(self, name="cabinet"):
        super().__init__(obj_type="all", duplicate_collision_geoms=False)
        self._name = name
        self._obj = self._get_object_subtree()
        self._get_object_properties()

    def _get_object_subtree(self):
        d, w, h, t = CABINET_HALF_DEPTH, CABINET_HALF_WIDTH, CABINET_HEIGHT, CABINET_WALL
        root = ET.Element("body", name="root")
        for name, pos, size in (
            ("bottom", (d, 0, t), (d, w, t)),
            ("top", (d, 0, h - t), (d, w, t)),
            ("left", (d, w - t, h / 2), (d, t, h / 2)),
            ("right", (d, -(w - t), h / 2), (d, t, h / 2)),
            ("back", (2 * d - t, 0, h / 2), (t, w, h / 2)),
        ):
            _box(root, f"carcass_{name}", pos, size, CABINET_RGBA)
        drawer = ET.SubElement(root, "body", name="drawer", pos="0 0 0")
        ET.SubElement(drawer, "inertial", pos=mjcf_floats((DRAWER_BOX_HALF_DEPTH, 0, HANDLE_HEIGHT)),
                      mass=mjcf_floats(DRAWER_MASS), diaginertia=mjcf_floats((0.01, 0.005, 0.01)))
        ET.SubElement(drawer, "joint", name="slide", type="slide", axis="-1 0 0", limited="true",
                      range=mjcf_floats((0.0, DRAWER_TRAVEL)), damping=mjcf_floats(DRAWER_DAMPING), armature="0.1",
                      frictionloss=mjcf_floats(BREAKAWAY_FORCE_RANGE[1]), solreffriction=mjcf_floats(FRICTION_SOLREF),
                      solimpfriction=mjcf_floats(FRICTION_SOLIMP))
        ft, fw, fh = DRAWER_FRONT_HALF_SIZE
        bd, bw, bh, bt = DRAWER_BOX_HALF_DEPTH, DRAWER_BOX_HALF_WIDTH, DRAWER_BOX_HEIGHT, DRAWER_BOX_WALL
        z0 = 2 * t + 0.003  # the box rides just above the carcass bottom
        for name, pos, size in (
            ("front", (-ft, 0, HANDLE_HEIGHT), (ft, fw, fh)),
            ("box_bottom", (bd, 0, z0 + bt), (bd, bw, bt)),
            ("box_left", (bd, bw - bt, z0 + bh / 2), (bd, bt, bh / 2)),
            ("box_right", (bd, -(bw - bt), z0 + bh / 2), (bd, bt, bh / 2)),
            ("box_back", (2 * bd - bt, 0, z0 + bh / 2), (bt, bw, bh / 2)),
        ):
            _box(drawer, f"drawer_{name}", pos, size, DRAWER_RGBA)
        bar_x = -2 * ft - HANDLE_STANDOFF
        _box(drawer, "handle", (bar_x, 0, HANDLE_HEIGHT), HANDLE_HALF_SIZE, HANDLE_RGBA, friction="1 0.005 0.0001")
        post_half_len = (HANDLE_STANDOFF - HANDLE_HALF_SIZE[0]) / 2
        for sign, name in ((1, "upper"), (-1, "lower")):
            _box(drawer, f"handle_post_{name}", (-2 * ft - post_half_len, 0, HANDLE_HEIGHT + sign * HANDLE_POST_Z),
                 (post_half_len, HANDLE_POST_HALF, HANDLE_POST_HALF), HANDLE_RGBA)
        ET.SubElement(drawer, "site", name="handle", pos=mjcf_floats((bar_x, 0, HANDLE_HEIGHT)), size="0.004",
                      rgba="1 0 0 0", type="sphere", group="1")
        return root

    @property
    def bottom_offset(self):
        return np.zeros(3)

    @property
    def top_offset(self):
        return np.array([0.0, 0.0, CABINET_HEIGHT])

    @property
    def horizontal_radius(self):
        return float(np.hypot(2 * CABINET_HALF_DEPTH, CABINET_HALF_WIDTH))
