"""What the wiping diagnostics share: the one definition of a pressing step, the height index, the board frame, the
grip's losses, the gripper command's flips, the carry over the board's edge and the strokes' figures."""

import functools
import inspect

import numpy as np

from phaforce_bench.core.data import Z  # the height in proprio (TCP position first); the sponge's too, in its state
from phaforce_bench.core.registry import get_task

WIPING_TASK = "wipe-id"  # whose environment declares the erase threshold (Wipe-OOD's subclasses it)


@functools.cache
def pressed_force():
    """N: the normal force above which the sponge presses the board hard enough to erase (the funnel's "pressed"):
    the default `erase_force_threshold` of the wiping environment, found through the task registry."""
    init = inspect.signature(get_task(WIPING_TASK).env_class.__init__)
    return init.parameters["erase_force_threshold"].default


def pressing(episode):
    """(F_n (T,), the steps the sponge presses the board (T,) bool) of an episode."""
    force = np.array([e["normal_force"] for e in episode.evaluations])
    return force, force > pressed_force()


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


# The band just outside the board's footprint that a carry onto the board crosses: as wide as the fingers reach below
# and beside the TCP, so that a TCP in it with its fingers below the board's top is where the board's side stops them.
EDGE_BAND = 0.05  # m


def edge_crossing(tcp_pos, board_pos, board_yaw, board_half_size):
    """How the TCP meets the board's edge: (the steps it spends in the EDGE_BAND outside the board's footprint, the
    lowest TCP height there (m; NaN if it never enters the band)). The demonstrations cross it on their way up and
    over in a few dozen steps, high; a carry at the table's height into a raised board stays there, low, for the rest
    of the episode (its fingers against the board's side)."""
    tcp = np.asarray(tcp_pos, float)
    xy = np.abs(board_frame(tcp, board_pos, board_yaw))
    half = np.asarray(board_half_size, float)[:2]
    band = np.all(xy <= half + EDGE_BAND, axis=1) & ~np.all(xy <= half, axis=1)
    return int(band.sum()), (float(tcp[band, Z].min()) if band.any() else float("nan"))


# A stroke's speed is read over a quarter second (6 control steps at f_c = 24 Hz): a diffusion chunk's per-step
# jitter would otherwise read as motion.
STROKE_WINDOW = 6  # control steps
STALLED_SPEED = 0.01  # m/s: the sponge crossing the board slower than 1 cm/s while pressing is stalled


def stroke_figures(tcp_pos, command_pos, force, dt):
    """Where a wipe's strokes are held back, from one episode's pressing steps (F_n > pressed_force()).

    tcp_pos, command_pos: (T, >=3) the TCP's position and the executed command's target at each step (world frame,
    m); force: (T,) F_n (N); dt: the control period (s). Medians over the pressing steps of: the TCP's and the
    command's lateral speeds over STROKE_WINDOW steps (cm/s), the command's lateral lead on the TCP (cm), its depth
    below the TCP (cm: the impedance law presses with K_z times it) and F_n; and the share of pressing steps whose
    TCP is stalled (< STALLED_SPEED). A command that runs ahead of a stalled TCP is held back by the contact; a
    command that stalls with it is the policy's."""
    tcp, cmd = np.asarray(tcp_pos, float), np.asarray(command_pos, float)
    force = np.asarray(force, float)
    pressing = force > pressed_force()
    pressing[len(force) - STROKE_WINDOW:] = False  # a speed needs the window after the step
    if not pressing.any():
        return {"pressing_steps": 0}
    w = STROKE_WINDOW

    def speed(p):
        v = np.full(len(p), np.nan)
        v[:len(p) - w] = np.linalg.norm(p[w:, :2] - p[:-w, :2], axis=1) / (w * dt)
        return v[pressing]

    tcp_speed = speed(tcp)
    return {"pressing_steps": int(pressing.sum()),
            "tcp_speed_cm_s": float(np.median(tcp_speed) * 100),
            "command_speed_cm_s": float(np.median(speed(cmd)) * 100),
            "command_lead_cm": float(np.median(np.linalg.norm(cmd[pressing, :2] - tcp[pressing, :2], axis=1)) * 100),
            "command_depth_cm": float(np.median(tcp[pressing, Z] - cmd[pressing, Z]) * 100),
            "F_n": float(np.median(force[pressing])),
            "stalled_share": float(np.mean(tcp_speed < STALLED_SPEED))}


def board_at_demo_height(env, held_below):
    """make_shift for core.executor.ShiftedPerception on a wiping env: the board's raise (its geometry's
    `board_raise`, m) while the TCP is over the board's footprint after the gripper has first closed on something
    (an observed width below `held_below`, TaskSpec.gripper_held_below), 0 before and elsewhere. The arm starts over
    the board and the sponge lies on the table, which is not raised: the approach and the grasp are perceived as they
    are, and only the carry onto the board and the wipe see the demonstrations' heights."""
    def make_shift():
        g = env.task_geometry()
        lift, pos, yaw, half = g["board_raise"], g["board_pos"], g["board_yaw"], g["board_half_size"]
        closed = False

        def shift(obs):
            nonlocal closed
            closed = closed or float(np.atleast_1d(obs["gripper_width"])[0]) < held_below
            x, y = board_frame(np.asarray(obs["tcp_pose"], float)[None, :2], pos, yaw)[0]
            return lift if closed and abs(x) <= half[0] and abs(y) <= half[1] else 0.0
        return shift
    return make_shift
