"""The paper's wiping figures: the wiping score of a step and the per-episode table entries (numpy only)."""

import numpy as np

from robosuite_tasks.wiping.constants import (
    ERASE_FORCE_THRESHOLD,
    FULL_WIPE_FRACTION,
    OVER_PRESSURE_FORCE,
    PHASES,
    SUCCESS_ERASED_FRACTION,
    UNDER_PRESSURE_FORCE,
)

WIPING_METRICS = ("wiping_score", "mean_normal_force", "over_pressure_ratio", "under_pressure_ratio")


def wiping_score(erased_fraction):
    """The paper's wiping score: 1 fully wiped (>= 95 %), 0.5 partially (>= 50 %), 0 otherwise."""
    if erased_fraction >= FULL_WIPE_FRACTION:
        return 1.0
    if erased_fraction >= SUCCESS_ERASED_FRACTION:
        return 0.5
    return 0.0


def wiping_metrics(evaluations, phase_labels):
    """The paper's wiping table entries for one episode.

    wiping_score: of the last step (1 / 0.5 / 0). Over the steps labelled `wiping`: mean_normal_force
    (F_n mean, N), over_pressure_ratio (fraction with F_n > 25 N), under_pressure_ratio (F_n < 2.5 N);
    NaN when no step is labelled `wiping`. evaluations[t] is the evaluate() dict after action t, and
    phase_labels[t] the phase of step t.
    """
    phase_labels = np.asarray(phase_labels)
    if len(evaluations) != len(phase_labels):
        raise ValueError(f"{len(evaluations)} evaluate() dicts but {len(phase_labels)} phase labels: "
                         "expected one per step")
    if len(evaluations) == 0:
        raise ValueError("an episode needs at least one step to be scored")
    force = np.array([e["normal_force"] for e in evaluations], dtype=np.float64)
    wiping = force[phase_labels == PHASES.index("wiping")]
    if len(wiping) == 0:
        nan = float("nan")
        stats = dict(mean_normal_force=nan, over_pressure_ratio=nan, under_pressure_ratio=nan)
    else:
        stats = dict(
            mean_normal_force=float(np.mean(wiping)),
            over_pressure_ratio=float(np.mean(wiping > OVER_PRESSURE_FORCE)),
            under_pressure_ratio=float(np.mean(wiping < UNDER_PRESSURE_FORCE)),
        )
    return dict(wiping_score=float(evaluations[-1]["wiping_score"]), **stats)


# F_n of the wiping steps, histogrammed per trial (1 N bins up to 60 N; the last bin takes everything above)
WIPING_HISTOGRAMS = {"normal_force": tuple(float(x) for x in range(0, 61)) + (1e6,)}


def wiping_series(evaluations, phase_labels):
    """Per-step values kept as histograms (WIPING_HISTOGRAMS' bins): F_n over the steps labelled `wiping`."""
    force = np.array([e["normal_force"] for e in evaluations], dtype=np.float64)
    return {"normal_force": force[np.asarray(phase_labels) == PHASES.index("wiping")]}


PRESSED_FORCE = ERASE_FORCE_THRESHOLD  # N: pressing hard enough to erase (the funnel's "pressed"; the labeller's contact is lower)
TOUCH_FORCE = 0.5  # N: any sponge-board contact


def _held_on_board(e):
    return e["sponge_grasped"] and e["in_wiping_region"] and e["normal_force"] > TOUCH_FORCE


# The funnel (TaskSpec.funnel), as (name, evaluate() dict -> bool, description): where a wiping trial stops.
WIPING_FUNNEL = (
    ("grasped", lambda e: e["sponge_grasped"], "both pads on the sponge"),
    ("on_board", _held_on_board, f"the held sponge touching the marked region (F_n > {TOUCH_FORCE:g} N)"),
    ("pressed", lambda e: e["sponge_grasped"] and e["normal_force"] > PRESSED_FORCE,
     f"the held sponge pressing the board (F_n > {PRESSED_FORCE:g} N)"),
    ("erased_half", lambda e: e["erased_fraction"] >= SUCCESS_ERASED_FRACTION,
     f"{SUCCESS_ERASED_FRACTION:.0%} of the cells erased"),
    ("erased_95", lambda e: e["erased_fraction"] >= FULL_WIPE_FRACTION, f"{FULL_WIPE_FRACTION:.0%} erased"),
    ("lifted_holding", lambda e: bool(e["success"]), "half erased and the sponge lifted clear, still held "
     "(the success condition, before its 0.5 s hold)"),
)
