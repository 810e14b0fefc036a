"""The declaration of DrawerOpening, task "drawer" (entry point of setup.cfg, group phaforce_bench.tasks).

Channels are TCP-frame: z is the pull (TCP z points into the drawer front), yaw a twist about it;
x, y, roll, pitch are orthogonal to the pull, where yielding relieves binding. The env, the expert
and the validity check are named by reference, imported when used.
"""

from phaforce_bench.lib.spec import Milestone, Phase, TaskSpec, ValidityCheck, comply_teacher
from robosuite_tasks.drawer.constants import HORIZON, OPEN_WIDTH, PULL_SUBSPACE, STIFF_PULL_LABEL, UNLOCK_SUBSPACE
from robosuite_tasks.drawer.labels import label_drawer
from robosuite_tasks.drawer.metrics import DRAWER_FUNNEL, DRAWER_METRICS, drawer_metrics

DRAWER = TaskSpec(
    name="drawer",
    env="robosuite_tasks.drawer.env:DrawerOpening",
    phases=(
        Phase("pick"),
        Phase("unlock", UNLOCK_SUBSPACE, comply_teacher(UNLOCK_SUBSPACE)),
        Phase("pull", PULL_SUBSPACE, comply_teacher(PULL_SUBSPACE)),
        Phase("done"),
    ),
    labeller=label_drawer,
    expert="robosuite_tasks.drawer.expert:DrawerExpert",
    horizon=HORIZON,
    gripper_levels=(OPEN_WIDTH, 0.0),  # open before the grasp, closed on the bar (the expert ramps between)
    # Measured in the demonstrations: 20 mm closed on the bar, >= 32.5 mm before the close (45-50 mm open).
    gripper_held_below=0.027,
    metrics=DRAWER_METRICS,
    episode_metrics=drawer_metrics,
    funnel=tuple(Milestone(*m) for m in DRAWER_FUNNEL),
    object_height_dims=(2,),  # the handle's z
    gym_id="DrawerOpening-v0",
    # 3: evaluation protocol v3 (success is the condition held for 0.5 s, which ends the episode; the horizon with
    # headroom). Versions 1 and 2 scored the state at the horizon.
    version="3",
    description="grasp a drawer's bar handle, break its detent, pull it 15 cm open without binding",
    validity_checks=(ValidityCheck(STIFF_PULL_LABEL, run="robosuite_tasks.drawer.validity:stiff_pull"),),
)
