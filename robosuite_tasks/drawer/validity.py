"""Validity check of DrawerOpening: a stiff pull along the perceived axis binds the drawer."""

from functools import partial

from phaforce_bench.core.figures import expert_figures
from robosuite_tasks.drawer.constants import STIFF_PULL_LABEL
from robosuite_tasks.drawer.expert import DrawerExpert


def stiff_pull(spec, seeds):
    """{STIFF_PULL_LABEL: figures} of the expert without its lateral compliance, plus `jammed` (episodes that
    jammed during the expert's own pull phase)."""
    out, episodes = expert_figures(spec, seeds, expert=partial(DrawerExpert, compliant=False))
    per = [spec.episode_metrics(e.evaluations, e.expert_phase) for e in episodes]
    out["jammed"] = int(sum(bool(p["jammed"]) for p in per))
    return {STIFF_PULL_LABEL: out}
