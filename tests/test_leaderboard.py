"""`phaforce-bench leaderboard`: results folders merged and ranked; a method registered from outside the package is
a row like the project's own; records of different task or executor versions are not merged; a profile's recipe
is one row over every task, a recipe changed from it a row apart."""

import json
from pathlib import Path

import numpy as np
import pytest

from phaforce_bench.app.cli import main
from phaforce_bench.app.evaluate import evaluate
from phaforce_bench.app.records import config_hash
from phaforce_bench.app.train import resolved_config
from phaforce_bench.app.leaderboard import profile_hash
from phaforce_bench.reporting.leaderboard import leaderboard
from phaforce_bench.core.policy import Policy, PolicyConfig
from phaforce_bench.core.registry import get_task, register_method
from phaforce_bench.reporting.tables import RecordError

ROOT = Path(__file__).resolve().parents[1]


def record(folder, method, task, successes, trials=20, score=None, name=None, **run):
    """An evaluation summary of `method` on `task`, trained with the cpu profile's recipe for the task unless `run`
    says otherwise (its config_hash: the profile's for the task)."""
    folder.mkdir(parents=True, exist_ok=True)
    metrics = {"wiping_score": score} if score is not None else {}
    results = {"task": task, "trials": trials, "successes": successes, "metrics": metrics}
    profile = run.get("profile", "cpu")
    run = {"method": method, "profile": profile, "task": task,
           "config_hash": profile_hash(method, profile, task) or f"h-{method}", "code_version": "0.1.0",
           "task_version": "1", "executor_version": 2, "protocol": {"success_hold_steps": 12, "early_stop": True},
           **run}
    (folder / f"eval_{name or method}_{task}.summary.json").write_text(json.dumps({"run": run, "results": results}))


def test_folders_merge_into_one_table_ranked_by_tasks_covered_then_average_success_then_wiping_score(tmp_path):
    record(tmp_path / "a" / "eval", "dp", "usb", 10)
    record(tmp_path / "a" / "eval", "dp", "wipe-id", 10, score=0.3)
    record(tmp_path / "b", "phaforce", "usb", 16)
    record(tmp_path / "b", "phaforce", "wipe-id", 4, score=0.5)  # the same 50 % average as dp, a better score
    record(tmp_path / "b", "rdp", "usb", 20)
    table = leaderboard([tmp_path / "a", tmp_path / "b"], profile_hash=profile_hash)
    ranked = [(row["markdown"][0], row["markdown"][1], row["markdown"][-2]) for row in table.cells]
    # rdp's 100 % over one task ranks below the averages over two
    assert ranked == [("1", "PhaForce", "50.0"), ("2", "DP", "50.0"), ("3", "RDP", "100.0")]
    assert table.values[0]["wiping_score"] == 0.5 and table.values[2]["tasks"] == 1


def test_records_of_different_task_or_executor_versions_are_not_merged(tmp_path):
    record(tmp_path / "a", "dp", "usb", 10)
    record(tmp_path / "b", "phaforce", "usb", 16, task_version="2")
    with pytest.raises(RecordError, match="task 'usb' is version 1 in .* and version 2 in"):
        leaderboard([tmp_path / "a", tmp_path / "b"])
    record(tmp_path / "c", "phaforce", "usb", 16, executor_version=1)
    with pytest.raises(RecordError, match="executor 'executor' is version 2 in .* and version 1 in"):
        leaderboard([tmp_path / "a", tmp_path / "c"])
    assert main(["leaderboard", str(tmp_path / "a"), str(tmp_path / "c")]) == 2


@register_method
class StandStill(Policy):
    """A researcher's own method, registered from outside the package: it holds the start pose."""

    name = "test-stand-still"

    def __init__(self, config=None, shapes=None, task=None):
        super().__init__(config or PolicyConfig(obs_mode="state"), shapes or {}, task)

    def plan(self, obs_seq):
        pose = obs_seq["proprio"][-1]
        return np.tile(np.array([*pose[:3], 1.0, 0.0, 0.0, 0.0, 0.0]), (16, 1))


def test_an_outside_method_evaluated_through_the_one_metrics_path_is_a_leaderboard_row(tmp_path, capsys):
    evaluate(StandStill(), get_task("table-press"), trials=1, seed=5, jsonl=tmp_path / "mine" / "eval_mine.jsonl",
             log=lambda *a: None)
    record(tmp_path / "theirs", "dp", "table-press", 1, trials=1)
    assert main(["leaderboard", str(tmp_path / "mine"), str(tmp_path / "theirs"), "--csv",
                 str(tmp_path / "board.csv")]) == 0
    out = capsys.readouterr().out
    assert "| 1 | DP | cpu |" in out and "| 2 | test-stand-still | ? |" in out  # "?": not trained under a profile
    assert "| table-press | Avg SR |" in out.splitlines()[2]  # a task of one's own is a column too
    assert "test-stand-still" in (tmp_path / "board.csv").read_text()


def test_a_profiles_recipe_for_each_task_is_one_row_and_a_recipe_changed_from_it_a_row_apart(tmp_path):
    # the cpu profile trains wiping longer (TASK_PROFILES): another config hash, the same recipe, one row
    usb, wiping = profile_hash("dp", "cpu", "usb"), profile_hash("dp", "cpu", "wipe-id")
    assert usb and wiping and usb != wiping
    record(tmp_path / "a", "dp", "usb", 10)
    record(tmp_path / "a", "dp", "wipe-id", 12, score=0.4)
    record(tmp_path / "a", "dp", "wipe-ood", 2, score=0.2, train_task="wipe-id", config_hash=wiping)
    # a training of the same method and profile with --set train_steps=3000: a recipe of its own
    changed = config_hash(resolved_config("dp", "cpu", {"train_steps": 3000}, task="usb"))
    record(tmp_path / "b", "dp", "usb", 18, config_hash=changed, name="dp_set")
    table = leaderboard([tmp_path / "a", tmp_path / "b"], profile_hash=profile_hash)
    rows = [(v["method"], v["profile"], v["recipe"], v["tasks"], v["config_hash"]) for v in table.values]
    assert rows == [("dp", "cpu", "profile", 3, f"{usb} (usb); {wiping} (wipe-id, wipe-ood)"),
                    ("dp", "cpu", "changed", 1, changed)]
    assert [cell["markdown"][2] for cell in table.cells] == ["cpu", "cpu, changed"]


def test_the_committed_cpu_study_ranks_one_row_per_method_over_every_task_it_evaluated():
    records = [json.loads(p.read_text())["run"] for p in sorted((ROOT / "results" / "cpu" / "eval").glob(
        "*.summary.json"))]
    table = leaderboard([ROOT / "results" / "cpu"], profile_hash=profile_hash)
    methods = [v["method"] for v in table.values]
    assert sorted(methods) == sorted({r["method"] for r in records})  # each method once (not 14 rows for 7)
    for v in table.values:
        assert v["recipe"] == "profile"
        assert v["tasks"] == len({r["task"] for r in records if r["method"] == v["method"]})
    assert methods[0] == "phaforce" and table.values[0]["tasks"] == 5
    assert len(leaderboard([ROOT / "results" / "cpu"]).values) > len(methods)  # without the profiles: by hash


def test_leaderboard_imports_what_import_names(capsys):
    # the option was parsed and ignored before (exit 0 with a module that does not exist)
    assert main(["leaderboard", "results/archive/protocol_v2/cpu", "--import", "no_such_module_here"]) == 2
    assert "no_such_module_here" in capsys.readouterr().err
