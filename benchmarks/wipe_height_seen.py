"""Study variants of the wiping tasks whose state observation includes the board's perceived height.

The shipped tasks leave it out (robosuite_tasks/wiping/env.py, `_perceived_object_state`); these variants
measure what that choice does (BENCHMARKS.md, "Wipe-OOD"). Use with `--import benchmarks.wipe_height_seen`
on collect, train and eval: tasks "wipe-id-height" (demonstrations, Wipe-ID) and "wipe-ood-height".
"""
from dataclasses import replace

from phaforce_bench.core.registry import get_task, register_task

WIPE_ID_HEIGHT = replace(get_task("wipe-id"), name="wipe-id-height", env_kwargs={"observe_board_height": True},
                         gym_id=None, description="wipe-id, the board's height in the state observation")
WIPE_OOD_HEIGHT = replace(get_task("wipe-ood"), name="wipe-ood-height", train_task="wipe-id-height",
                          env_kwargs={**get_task("wipe-ood").env_kwargs, "observe_board_height": True},
                          gym_id=None, description="wipe-ood, the board's height in the state observation")
for spec in (WIPE_ID_HEIGHT, WIPE_OOD_HEIGHT):
    register_task(spec)
