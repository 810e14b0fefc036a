"""A task and a method from outside this repository, installed the way a lab's own package would be.

A temporary distribution (a `*.dist-info` with `entry_points.txt`) is put on sys.path; its task and
its method are then collected, trained and evaluated through the CLI by name only, with spawned
collection workers that find the task the same way. Nothing here registers anything by hand.
"""

import json
import sys
import textwrap

import pytest

from phaforce_bench.app.cli import main
from phaforce_bench.core.registry import METHODS, TASKS

TASK_MODULE = '''
"""Someone else's task: move the TCP 3 cm to a perceived point in free space."""

from collections import OrderedDict

import numpy as np

from phaforce_bench.core.expert import ScriptedExpert
from phaforce_bench.lib.spec import Phase, TaskSpec
from robosuite_tasks.contact_env import ContactRichEnv


class OutsideReach(ContactRichEnv):
    """Reach a point beside the start pose.

    Task: move the TCP to a goal point 2-3 cm away in free space.
    Randomisation: the goal, per axis.
    Success: the TCP within 1.5 cm of the goal.
    """

    def _reset_task(self):
        self.start = np.array([0.15, 0.0, 0.95])
        self.goal = self.start + self.rng.uniform(-0.03, 0.03, 3)
        self.set_arm_to_tcp_pose(self.start, [1.0, 0.0, 0.0, 0.0])

    def _perceived_object_state(self):
        return OrderedDict(goal=self.goal)

    def _check_success(self):
        return hasattr(self, "goal") and np.linalg.norm(self.tcp_pose()[0] - self.goal) < 0.015


class ReachExpert(ScriptedExpert):
    def _reset(self, obs):
        self.start, self.quat = obs["tcp_pose"][:3], obs["tcp_pose"][3:]
        self.phase = "reach"

    def _act(self, obs):
        s = min(1.0, self.t / 12)
        return self.start + s * (self.env.perceived_state()["goal"] - self.start), self.quat, 0.0


def label(signals, geometry):
    zeros = np.zeros(len(signals["wrench"]), dtype=np.int64)
    return zeros, zeros


REACH = TaskSpec(name="outside-reach", env="outside_lab.tasks:OutsideReach", phases=(Phase("reach"),),
                 labeller=label, expert="outside_lab.tasks:ReachExpert", horizon=24, gym_id="OutsideReach-v0",
                 description="an outside package's task")
'''

METHOD_MODULE = '''
"""Someone else's method: a linear map from the last observation to the whole chunk."""

import numpy as np
import torch
from torch import nn

from phaforce_bench.lib.geometry import action10_to_action8
from phaforce_bench.core.policy import Chunk, Policy, PolicyConfig


class LinearChunkPolicy(Policy):
    name = "outside_linear"
    label = "Linear chunk (outside lab)"  # no table_order: its rows follow the project's

    def __init__(self, config, shapes, task=None):
        super().__init__(config, shapes, task)
        d_in = shapes["proprio"][0] + shapes["object_state"][0]
        self.net = nn.Linear(d_in, config.horizon * config.action_dim)

    def _predict(self, obs):
        x = torch.cat([obs["proprio"][:, -1], obs["object_state"][:, -1]], -1)
        return self.net(x).reshape(len(x), self.config.horizon, self.config.action_dim)

    def loss(self, batch):
        loss = torch.nn.functional.mse_loss(self._predict(batch["obs"]), batch["action"])
        return loss, {"mse": float(loss.detach())}

    @torch.no_grad()
    def plan(self, obs_seq):
        obs = {k: torch.as_tensor(np.asarray(v, dtype=np.float32))[None] for k, v in obs_seq.items()}
        actions = action10_to_action8(self._predict(obs)[0].double().numpy())
        actions[:, 7] = np.clip(actions[:, 7], 0.0, 0.1)
        return Chunk(actions)
'''

ENTRY_POINTS = """\
[phaforce_bench.tasks]
outside-reach = outside_lab.tasks:REACH

[phaforce_bench.methods]
outside_linear = outside_lab.method:LinearChunkPolicy
"""


@pytest.fixture
def outside_lab(tmp_path, monkeypatch):
    site = tmp_path / "site"
    (site / "outside_lab").mkdir(parents=True)
    (site / "outside_lab" / "__init__.py").write_text("")
    (site / "outside_lab" / "tasks.py").write_text(textwrap.dedent(TASK_MODULE))
    (site / "outside_lab" / "method.py").write_text(textwrap.dedent(METHOD_MODULE))
    info = site / "outside_lab-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: outside-lab\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    monkeypatch.syspath_prepend(str(site))
    yield tmp_path
    for name in [m for m in sys.modules if m == "outside_lab" or m.startswith("outside_lab.")]:
        del sys.modules[name]  # the next test installs its own copy
    TASKS.forget("outside-reach")
    METHODS.forget("outside_linear")


def test_an_outside_task_and_method_are_collected_trained_and_evaluated_by_name(outside_lab, capsys):
    assert "outside-reach" in TASKS.names() and "outside_linear" in METHODS.names()
    assert TASKS.reference("outside-reach") == "outside_lab.tasks:REACH"
    data, run = outside_lab / "reach.hdf5", outside_lab / "run"
    # Two spawned workers: they find the task by its entry point, with no --import.
    assert main(["collect", "--task", "outside-reach", "--episodes", "4", "--out", str(data), "--workers", "2"]) == 0
    assert main(["train", "--method", "outside_linear", "--task", "outside-reach", "--data", str(data),
                 "--profile", "smoke", "--out", str(run)]) == 0
    assert main(["eval", "--checkpoint", str(run / "policy.pt"), "--task", "outside-reach", "--trials", "2",
                 "--out", str(outside_lab / "eval.jsonl")]) == 0
    summary = json.loads((outside_lab / "eval.summary.json").read_text())
    assert summary["run"]["method"] == "outside_linear" and summary["run"]["task"] == "outside-reach"
    assert summary["run"]["profile"] == "smoke" and summary["results"]["trials"] == 2
    capsys.readouterr()
    assert main(["tasks"]) == 0 and "| outside-reach | `OutsideReach` | reach |" in capsys.readouterr().out
    assert main(["methods"]) == 0 and "outside_lab.method:LinearChunkPolicy" in capsys.readouterr().out


def test_an_outside_methods_records_are_a_main_table_row_with_its_own_label_after_the_projects(outside_lab):
    folder = outside_lab / "eval"
    folder.mkdir()
    for method, successes in (("dp", 10), ("outside_linear", 12), ("phaforce", 15)):  # by name it would be 2nd
        results = {"task": "usb", "trials": 20, "successes": successes, "metrics": {}}
        (folder / f"eval_{method}_usb.summary.json").write_text(
            json.dumps({"run": {"method": method, "profile": "cpu", "task": "usb"}, "results": results}))
    assert main(["tables", str(folder), "--out", str(outside_lab / "tables")]) == 0
    rows = (outside_lab / "tables" / "main.md").read_text().splitlines()[2:]
    assert [row.split(" | ")[0] for row in rows] == ["| DP", "| PhaForce", "| Linear chunk (outside lab)"]
    assert rows[2].split(" | ")[2] == "60 [39, 78]"  # its own record, in its own row


def test_a_broken_outside_entry_point_names_itself(outside_lab):
    (outside_lab / "site" / "outside_lab" / "method.py").write_text("raise ImportError('missing dependency xyz')\n")
    with pytest.raises(ValueError, match=r"method 'outside_linear': its entry point 'outside_lab.method:"
                                         r"LinearChunkPolicy' does not load: ImportError: missing dependency xyz"):
        METHODS.get("outside_linear")
