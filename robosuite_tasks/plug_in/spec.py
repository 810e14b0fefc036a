"""The declarations of the plug-in tasks "charger" and "usb" (entry points of setup.cfg, group phaforce_bench.tasks).

Phases, corrective subspaces and teachers follow the paper's Table I. Teachers in the spec's sign
convention (compliance along the measured external wrench): search yields to tangential friction and
the jamming torque (x, y, yaw); insert tracks F_z* (pushes on while F_z > F_z*) and relieves the torque
about the axis. The env, the expert and the validity check are named by reference, imported when used.
"""

from dataclasses import replace

from phaforce_bench.lib.spec import Milestone, Phase, TaskSpec, ValidityCheck, comply_teacher, force_tracking_teacher
from robosuite_tasks.plug_in.constants import (
    BLIND_INSERTION_LABEL,
    GRIP_COMMAND_WIDTH,
    HORIZON,
    INSERT_FZ_TARGET,
    INSERT_SUBSPACE,
    SEARCH_SUBSPACE,
    USB_HORIZON,
)
from robosuite_tasks.plug_in.labels import label_plug_in
from robosuite_tasks.plug_in.metrics import (PLUG_IN_FAILURE_MODES, PLUG_IN_FUNNEL, PLUG_IN_METRICS,
                                             plug_in_failure_mode, plug_in_metrics)

PLUG_IN_PHASES = (
    Phase("approach"),
    Phase("search", SEARCH_SUBSPACE, comply_teacher(SEARCH_SUBSPACE)),
    Phase("recovery"),  # retreat and retry: Slow's job, no Fast subspace
    Phase("insert", INSERT_SUBSPACE, force_tracking_teacher(fz_target=INSERT_FZ_TARGET, comply_channels=("yaw",))),
    Phase("done"),
)

CHARGER = TaskSpec(
    name="charger",
    env="robosuite_tasks.plug_in.env:ChargerPlugIn",
    phases=PLUG_IN_PHASES,
    labeller=label_plug_in,
    expert="robosuite_tasks.plug_in.expert:PlugInExpert",
    horizon=HORIZON,
    gripper_levels=(GRIP_COMMAND_WIDTH,),  # the plug is held closed throughout
    gripper_held_below=0.03,  # measured: 17.9 mm on the plug throughout
    metrics=PLUG_IN_METRICS,
    episode_metrics=plug_in_metrics,
    failure_modes=PLUG_IN_FAILURE_MODES,
    failure_mode=plug_in_failure_mode,
    funnel=tuple(Milestone(*m) for m in PLUG_IN_FUNNEL),
    object_height_dims=(2,),  # the socket entrance's z
    gym_id="ChargerPlugIn-v0",
    # 3: evaluation protocol v3 (success is the condition held for 0.5 s, which ends the episode; the horizon with
    # headroom). Versions 1 and 2 scored the state at the horizon.
    version="3",
    description="Charger plug-in: 12 x 6 mm pin, 0.5 mm clearance, socket pose randomised; seated and within 3 deg",
    validity_checks=(ValidityCheck(BLIND_INSERTION_LABEL, run="robosuite_tasks.plug_in.validity:blind_insertion"),),
)

USB = replace(
    CHARGER,
    name="usb",
    env="robosuite_tasks.plug_in.env:USBPlugIn",
    horizon=USB_HORIZON,
    gym_id="USBPlugIn-v0",
    description="USB plug-in: 12 x 4.5 mm pin, 0.25 mm clearance, socket pose randomised; seated and within 3 deg",
)
