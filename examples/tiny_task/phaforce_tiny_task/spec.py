"""The declaration of TablePress, task "table-press" (entry point of pyproject.toml, group phaforce_bench.tasks).

The env and the expert are named by "module:attr" reference, imported only when an env is made or an expert run;
this module imports the numpy-only ones (constants, labels), so reading the declaration loads no simulator.
"""

from phaforce_bench.lib.spec import Phase, TaskSpec, force_tracking_teacher
from phaforce_tiny_task.constants import HORIZON, PRESS_FORCE
from phaforce_tiny_task.labels import label_table_press

TABLE_PRESS = TaskSpec(
    name="table-press",
    env="phaforce_tiny_task.env:TablePress",
    phases=(
        Phase("approach"),
        # B_k: z only; the teacher tracks F_z* = -10 N (F_z = -F_n: the external force on the tool while pressing)
        Phase("press", ("z",), force_tracking_teacher(-PRESS_FORCE)),
        Phase("done"),
    ),
    labeller=label_table_press,
    expert="phaforce_tiny_task.expert:TablePressExpert",
    horizon=HORIZON,
    gym_id="TablePress-v0",
    description="press the gripper onto the table with 10 N",
)
