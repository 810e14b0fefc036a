"""The declarations of the wiping tasks "wipe-id" and "wipe-ood" (entry points of setup.cfg, group
phaforce_bench.tasks).

Phases pick, approach, wiping, done; only `wiping` is force-critical (corrective subspace z, teacher
tracking F_z* = -12 N). wipe-ood trains on wipe-id's demonstrations (the paper's protocol) and is
evaluated with the board raised 3 cm. The envs, the expert and the validity check are named by
reference, imported when used.
"""

from dataclasses import replace

from phaforce_bench.lib.spec import Milestone, Phase, TaskSpec, ValidityCheck, force_tracking_teacher
from robosuite_tasks.wiping.constants import (
    CLOSED_WIDTH,
    HORIZON,
    LABEL_GRASP_WIDTH_TOL,
    OOD_BOARD_RAISE,
    OPEN_WIDTH,
    SPONGE_HALF_SIZE,
    WIPING_FZ_TARGET,
)
from robosuite_tasks.wiping.labels import label_wiping
from robosuite_tasks.wiping.metrics import (WIPING_FUNNEL, WIPING_HISTOGRAMS, WIPING_METRICS, wiping_metrics,
                                            wiping_series)

WIPING_PHASES = (
    Phase("pick"),
    Phase("approach"),
    Phase("wiping", subspace=("z",), teacher=force_tracking_teacher(WIPING_FZ_TARGET)),  # F_z* = -12 N
    Phase("done"),
)

WIPE_ID = TaskSpec(
    name="wipe-id",
    env="robosuite_tasks.wiping.env:Wiping",
    phases=WIPING_PHASES,
    labeller=label_wiping,
    expert="robosuite_tasks.wiping.expert:WipingExpert",
    horizon=HORIZON,
    gripper_levels=(OPEN_WIDTH, CLOSED_WIDTH),
    # Measured in the demonstrations: 49.5 mm closed on the 5 cm sponge, 80 mm open. Below 30 mm (the labeller's
    # grasp tolerance, 20 mm under the sponge's width) the fingers have closed past the sponge, on nothing.
    gripper_held_below=0.065,
    gripper_held_above=2 * SPONGE_HALF_SIZE[1] - LABEL_GRASP_WIDTH_TOL[0],
    metrics=WIPING_METRICS,
    episode_metrics=wiping_metrics,
    histograms=WIPING_HISTOGRAMS,
    episode_series=wiping_series,
    funnel=tuple(Milestone(*m) for m in WIPING_FUNNEL),
    object_height_dims=(2,),  # the sponge's z (the board's height is not observed)
    gym_id="Wiping-v0",
    # 2: the state observation gained erased_fraction and lost the board's height. 3: evaluation protocol
    # v3 (success is the condition held for 0.5 s, which ends the episode; the horizon with headroom). 4: the expert
    # wipes each stroke at its own force (expert.py, FORCE_TARGET_RANGE): new demonstrations, so new policies.
    version="4",
    description="pick a sponge and wipe a marked board region at a regulated normal force",
)

WIPE_OOD = replace(
    WIPE_ID,
    name="wipe-ood",
    env="robosuite_tasks.wiping.env:WipingOOD",
    env_kwargs={"board_raise": OOD_BOARD_RAISE},
    gym_id="WipingOOD-v0",
    description="wiping with the board raised 3 cm above the demonstration height",
    train_task="wipe-id",
    validity_checks=(ValidityCheck("ID nominal replayed open loop / with the wiping teacher as Fast corrector",
                                   run="robosuite_tasks.wiping.validity:ood_replays"),),
)
