"""MJCF objects of the plug-in tasks: the plug (body + rectangular pin) and the socket (walls, floor, chamfer)."""

import numpy as np
from robosuite.models.objects import CompositeObject

from phaforce_bench.lib.geometry import axis_angle_to_quat, quat_multiply, quat_to_mat, quat_xyzw_to_wxyz, yaw_to_quat
from robosuite_tasks.plug_in.constants import (
    CHAMFER_THICKNESS,
    CONTACT_SOLIMP,
    CONTACT_SOLREF,
    PIN_DENSITY,
    PIN_FRICTION,
    PLUG_BODY_BOTTOM_Z,
    PLUG_BODY_CENTER_Z,
    PLUG_BODY_DENSITY,
    PLUG_BODY_FRICTION,
    PLUG_BODY_HALF,
    SOCKET_FRICTION,
    SOCKET_HALF,
    SOCKET_HEIGHT,
)


def plug_object(name, pin_half_xy, pin_length, plug_rgba, pin_rgba):
    """The free plug: a body box and, below it along +z (the tool axis), the pin box; geoms "body" and "pin"."""
    bx, by, bz = PLUG_BODY_HALF
    px, py = pin_half_xy
    half_len = pin_length / 2.0
    return CompositeObject(
        name=name,
        total_size=(bx, by, bz + half_len),
        geom_types=["box", "box"],
        geom_sizes=[(bx, by, bz), (px, py, half_len)],
        geom_locations=[(0.0, 0.0, PLUG_BODY_CENTER_Z), (0.0, 0.0, PLUG_BODY_BOTTOM_Z + half_len)],
        geom_names=["body", "pin"],
        geom_rgbas=[plug_rgba, pin_rgba],
        geom_frictions=[PLUG_BODY_FRICTION, PIN_FRICTION],
        geom_condims=[4, 3],
        density=[PLUG_BODY_DENSITY, PIN_DENSITY],
        solref=CONTACT_SOLREF,
        solimp=CONTACT_SOLIMP,
        locations_relative_to_center=True,
        joints="default",
    )


def socket_object(name, hole_half_xy, hole_depth, chamfer, rgba):
    """The fixed socket: box geoms around a rectangular hole, a floor, and a 45-deg chamfer at the entrance."""
    hx, hy = hole_half_xy
    ox, oy = SOCKET_HALF
    top, ch, t = SOCKET_HEIGHT, chamfer, CHAMFER_THICKNESS
    floor_top = top - hole_depth
    lower_top = top - ch  # the straight walls end where the bevel starts
    boxes = []  # (name, centre, half-size, quat wxyz or None)
    boxes.append(("floor", (0.0, 0.0, floor_top / 2.0), (hx, hy, floor_top / 2.0), None))
    # Straight walls: x walls span the full y; y walls fit between them.
    for s in (1, -1):
        boxes.append((f"wall_x{'p' if s > 0 else 'n'}", (s * (hx + ox) / 2.0, 0.0, lower_top / 2.0),
                      ((ox - hx) / 2.0, oy, lower_top / 2.0), None))
        boxes.append((f"wall_y{'p' if s > 0 else 'n'}", (0.0, s * (hy + oy) / 2.0, lower_top / 2.0),
                      (hx, (oy - hy) / 2.0, lower_top / 2.0), None))
    if ch > 0.0:
        # The top ring, set back by the chamfer width so the bevel can join it.
        ztop = top - ch / 2.0
        for s in (1, -1):
            boxes.append((f"ring_x{'p' if s > 0 else 'n'}", (s * (hx + ch + ox) / 2.0, 0.0, ztop),
                          ((ox - hx - ch) / 2.0, oy, ch / 2.0), None))
            boxes.append((f"ring_y{'p' if s > 0 else 'n'}", (0.0, s * (hy + ch + oy) / 2.0, ztop),
                          (hx + ch, (oy - hy - ch) / 2.0, ch / 2.0), None))
        # Bevels: a thin box whose inner face runs from (edge, top - ch) to (edge + ch, top).
        a = ch / np.sqrt(2.0)  # half the bevel's slant length
        for side, yaw, edge, half_len in (("xp", 0.0, hx, hy + ch), ("xn", np.pi, hx, hy + ch),
                                          ("yp", np.pi / 2, hy, hx + ch), ("yn", -np.pi / 2, hy, hx + ch)):
            # In the side's own frame (outward = +x): tilt -45 deg about y, push back by t/2 along -normal.
            back = t / (2.0 * np.sqrt(2.0))
            local = np.array((edge + ch / 2.0 + back, 0.0, top - ch / 2.0 - back))
            rz = quat_to_mat(yaw_to_quat(yaw))
            q = quat_multiply(yaw_to_quat(yaw), axis_angle_to_quat(np.array((0.0, -np.pi / 4.0, 0.0))))
            boxes.append((f"chamfer_{side}", tuple(rz @ local), (a, half_len, t / 2.0), tuple(quat_xyzw_to_wxyz(q))))
    names, centres, sizes, quats = zip(*boxes)
    return CompositeObject(
        name=name,
        total_size=(ox, oy, top / 2.0),
        geom_types=["box"] * len(boxes),
        geom_sizes=[tuple(s) for s in sizes],
        geom_locations=[tuple(c) for c in centres],
        geom_quats=list(quats),
        geom_names=list(names),
        geom_rgbas=[rgba] * len(boxes),
        geom_frictions=[SOCKET_FRICTION] * len(boxes),
        geom_condims=[3] * len(boxes),
        density=1000.0,
        solref=CONTACT_SOLREF,
        solimp=CONTACT_SOLIMP,
        locations_relative_to_center=True,
        joints=None,  # fixed to the world; its pose is set per episode in the model
    )
