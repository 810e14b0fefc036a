"""Validity check of the plug-in tasks: without force feedback, perception alone rarely seats the plug."""

from phaforce_bench.core.figures import expert_figures
from robosuite_tasks.plug_in.constants import BLIND_INSERTION_LABEL
from robosuite_tasks.plug_in.expert import BlindInsertionExpert


def blind_insertion(spec, seeds):
    """{BLIND_INSERTION_LABEL: figures} of BlindInsertionExpert (straight down at the perceived pose) on `seeds`."""
    out, _ = expert_figures(spec, seeds, expert=BlindInsertionExpert)
    return {BLIND_INSERTION_LABEL: out}
