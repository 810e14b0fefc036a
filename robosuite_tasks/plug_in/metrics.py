"""Per-episode figures of the plug-in tasks, from the evaluate() dicts and the phase labels (numpy only)."""

import numpy as np

from robosuite_tasks.plug_in.constants import PHASES

PLUG_IN_METRICS = ("success", "depth_error_mm", "axis_angle_error_deg", "recoveries", "max_penetration_mm")


def plug_in_metrics(evaluations, phases):
    """Per-episode figures: success (seated and aligned), final depth and axis errors, recoveries."""
    last = evaluations[-1]
    phases = np.asarray(phases)
    recovery = PHASES.index("recovery")
    starts = np.flatnonzero((phases[1:] == recovery) & (phases[:-1] != recovery)) if len(phases) > 1 else []
    return {
        "success": float(last["success"]),
        "depth_error_mm": 1000.0 * last["depth_error"],
        "axis_angle_error_deg": last["axis_angle_error"],
        "recoveries": float(len(starts)),
        "max_penetration_mm": 1000.0 * max(e["penetration"] for e in evaluations),
    }
