"""Per-episode figures of DrawerOpening, from the evaluate() dicts and the phase labels (numpy only)."""

import numpy as np

from robosuite_tasks.drawer.constants import PHASES

DRAWER_METRICS = ("final_opening", "pull_lateral_force", "max_pull_lateral_force", "jammed")


def drawer_metrics(evaluations, phase):
    """final_opening (m); pull_lateral_force and max_pull_lateral_force (mean and peak N over the
    pull-phase steps); jammed (1.0 if the drawer was jammed at any pull-phase step)."""
    if not evaluations:
        raise ValueError("drawer_metrics needs at least one evaluate() dict")
    lateral = np.array([e["lateral_force"] for e in evaluations])
    jammed = np.array([e["jammed"] for e in evaluations])
    pull = np.asarray(phase)[: len(lateral)] == PHASES.index("pull")
    return {
        "final_opening": float(evaluations[-1]["drawer_opening"]),
        "pull_lateral_force": float(lateral[pull].mean()) if pull.any() else 0.0,
        "max_pull_lateral_force": float(lateral[pull].max()) if pull.any() else 0.0,
        "jammed": float(jammed[pull].any()),
    }


# The funnel (TaskSpec.funnel), as (name, evaluate() dict -> bool, description): where a drawer trial stops.
DRAWER_FUNNEL = (
    ("grasped", lambda e: e["handle_grasped"], "the fingers closed on the bar"),
    ("unlocked", lambda e: e["unlocked"], "the detent broken (4 mm of travel)"),
    ("pulled", lambda e: bool(e["success"]), "15 cm open (the success condition, before its 0.5 s hold)"),
)
