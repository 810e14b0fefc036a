"""Validity check of WipingOOD: ID demonstrations replayed on the raised board, without and with the Fast teacher."""

from phaforce_bench.core.registry import get_task
from phaforce_bench.core.teacher_replay import shift_replay_figures
from robosuite_tasks.wiping.constants import OPEN_LOOP_LABEL, TEACHER_LABEL


def ood_replays(spec, seeds):
    """{OPEN_LOOP_LABEL: ..., TEACHER_LABEL: ...}: the expert's demonstrations on the task `spec` trains on
    (spec.train_task, wipe-id), replayed on `spec`'s env open loop and with the wiping teacher as the Fast corrector."""
    figures = shift_replay_figures(get_task(spec.demo_task), spec, seeds)
    return {OPEN_LOOP_LABEL: figures["open_loop"], TEACHER_LABEL: figures["teacher"]}
