"""Per-episode figures of the plug-in tasks, from the evaluate() dicts and the phase labels (numpy only)."""

import numpy as np

from robosuite_tasks.plug_in.constants import PHASES

PLUG_IN_METRICS = ("success", "success_once", "depth_error_mm", "axis_angle_error_deg", "recoveries",
                   "max_penetration_mm")


def plug_in_metrics(evaluations, phases):
    """Per-episode figures: success (seated and aligned at the end of the episode, the task's success), success_once
    (seated and aligned at some step: a plug seated and then pushed out again counts here, not in success; robomimic
    ends a rollout there, ManiSkill reports both), final depth and axis errors, recoveries."""
    last = evaluations[-1]
    phases = np.asarray(phases)
    recovery = PHASES.index("recovery")
    starts = np.flatnonzero((phases[1:] == recovery) & (phases[:-1] != recovery)) if len(phases) > 1 else []
    return {
        "success": float(last["success"]),
        "success_once": float(any(e["success"] for e in evaluations)),
        "depth_error_mm": 1000.0 * last["depth_error"],
        "axis_angle_error_deg": last["axis_angle_error"],
        "recoveries": float(len(starts)),
        "max_penetration_mm": 1000.0 * max(e["penetration"] for e in evaluations),
    }


# Failure modes of a plug-in trial (the paper describes them; evaluate() records one per failed trial), in the order
# they are tested: a cause (slip) before its symptom (a pin that never went in).
PLUG_IN_FAILURE_MODES = ("slip", "partial_insertion", "stagnation", "other")
SLIP_SHIFT = 0.003  # m: the plug moved this far in the grip (the fingers hold it to ~1 mm in the demonstrations)
SLIP_ROTATION_DEG = 5.0  # or turned this far in it (in-hand offsets at reset are at most a few degrees)
IN_HOLE_FRACTION = 0.25  # final pin depth at least this share of the pin's length: it went in
ENTRANCE_RADIUS = 0.005  # m: the pin tip this close to the hole axis at the end, not in: stuck at the entrance


def plug_in_failure_mode(evaluations, phases):
    """The failure mode of an unsuccessful plug-in trial from its evaluate() dicts (None for a success):

    slip               the plug shifted > 3 mm or turned > 5 deg in the grip before the pin was in the hole (a
                       shift while pressing an inserted pin home is the press, not what stopped it);
    partial_insertion  it ends in the hole (depth >= 25 % of the pin) but not seated within tolerance (depth or axis);
    stagnation         it ends at the socket entrance (tip within 5 mm of the hole axis, not in): the paper's
                       "stagnation at the socket entrance";
    other              anything else (e.g. it never reached the socket).
    """
    last = evaluations[-1]
    if last["success"]:
        return None
    if any((e["in_hand_shift"] > SLIP_SHIFT or e["in_hand_rotation"] > SLIP_ROTATION_DEG)
           and e["insertion_depth"] < IN_HOLE_FRACTION * e["full_depth"] for e in evaluations):
        return "slip"
    if last["insertion_depth"] >= IN_HOLE_FRACTION * last["full_depth"]:
        return "partial_insertion"
    if last["lateral_error"] <= ENTRANCE_RADIUS:
        return "stagnation"
    return "other"


AT_SOCKET_HEIGHT = 0.005  # m: the pin tip at most this far above the entrance plane, over the hole: at the socket


# The funnel (TaskSpec.funnel), as (name, evaluate() dict -> bool, description): where a plug-in trial stops.
PLUG_IN_FUNNEL = (
    ("at_socket", lambda e: e["lateral_error"] <= ENTRANCE_RADIUS and e["insertion_depth"] >= -AT_SOCKET_HEIGHT,
     f"the pin tip within {ENTRANCE_RADIUS * 1000:g} mm of the hole axis and {AT_SOCKET_HEIGHT * 1000:g} mm of "
     "the entrance"),
    ("entered", lambda e: e["insertion_depth"] >= IN_HOLE_FRACTION * e["full_depth"] and not e["pin_in_wall"],
     f"the pin {IN_HOLE_FRACTION:.0%} of its length into the hole"),
    ("seated", lambda e: bool(e["success"]), "seated within 1 mm and 3 deg (the success condition, before its "
     "0.5 s hold)"),
)
