"""MJCF objects of the wiping tasks: the sponge, and the board with its grid of marker cells (and riser)."""

import numpy as np
from robosuite.models.objects import BoxObject
from robosuite.utils.mjcf_utils import new_body, new_geom

from robosuite_tasks.wiping.constants import (
    BOARD_FRICTION,
    BOARD_HALF_SIZE,
    BOARD_RGBA,
    BOARD_THICKNESS,
    MARKER_CELL_HALF,
    MARKER_CELLS,
    MARKER_PITCH,
    MARKER_RGBA,
    MARKER_THICKNESS,
    RISER_RGBA,
    SPONGE_BOARD_SOLIMP,
    SPONGE_BOARD_SOLREF,
    SPONGE_DENSITY,
    SPONGE_FRICTION,
    SPONGE_HALF_SIZE,
    SPONGE_RGBA,
    SPONGE_SOLIMP,
    SPONGE_SOLREF,
)


def sponge_object():
    """The free sponge box "sponge" (geom "sponge_g0"), firm against the pads and the table."""
    sponge = BoxObject(
        name="sponge", size=SPONGE_HALF_SIZE, density=SPONGE_DENSITY, friction=SPONGE_FRICTION,
        solref=SPONGE_SOLREF, solimp=SPONGE_SOLIMP, rgba=SPONGE_RGBA,
    )
    geom = sponge.get_obj().find("./geom[@name='sponge_g0']")
    geom.set("priority", "1")  # its firm contact and grip friction apply against the pads and the table
    geom.set("condim", "4")  # torsional friction: the grip resists the sponge turning under drag
    return sponge


def cell_center_local(i, j):
    """Centre (x, y) of marker cell (i, j) in the board frame."""
    return ((i - (MARKER_CELLS[0] - 1) / 2) * MARKER_PITCH, (j - (MARKER_CELLS[1] - 1) / 2) * MARKER_PITCH)


def board_body(pos, board_raise):
    """The static board body "board" at `pos` (its top face centre): plate "board_plate", a riser of height
    `board_raise` below it if > 0, and the visual-only marker cells "board_marker_<i>_<j>".

    Collision geoms are group 0, which robosuite's cameras hide; each gets a group-1 visual twin.
    """
    board = new_body(name="board", pos=pos)
    plate = dict(type="box", size=(*BOARD_HALF_SIZE, BOARD_THICKNESS / 2), pos=(0, 0, -BOARD_THICKNESS / 2),
                 rgba=BOARD_RGBA)
    board.append(new_geom(name="board_plate", **plate, friction=BOARD_FRICTION, solref=SPONGE_BOARD_SOLREF,
                          solimp=SPONGE_BOARD_SOLIMP, priority=2, condim=4))
    board.append(new_geom(name="board_plate_vis", **plate, contype=0, conaffinity=0, group=1))
    if board_raise > 0.0:
        riser = dict(type="box", size=(BOARD_HALF_SIZE[0] - 0.01, BOARD_HALF_SIZE[1] - 0.01, board_raise / 2),
                     pos=(0, 0, -BOARD_THICKNESS - board_raise / 2), rgba=RISER_RGBA)
        board.append(new_geom(name="board_riser", **riser))
        board.append(new_geom(name="board_riser_vis", **riser, contype=0, conaffinity=0, group=1))
    for i, j in np.ndindex(*MARKER_CELLS):
        board.append(new_geom(
            name=f"board_marker_{i}_{j}", type="box", size=(MARKER_CELL_HALF, MARKER_CELL_HALF, MARKER_THICKNESS / 2),
            pos=(*cell_center_local(i, j), MARKER_THICKNESS / 2), rgba=MARKER_RGBA,
            contype=0, conaffinity=0, group=1,
        ))
    return board
