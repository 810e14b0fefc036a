"""`phaforce-bench perf --substeps`: per task, the env's substep rate beside raw mj_step's and their ratio."""

import json

from phaforce_bench.app.cli import main


def test_perf_substeps_times_the_env_against_raw_mj_step_per_task(tmp_path, capsys):
    out = tmp_path / "substeps.json"
    code = main(["perf", "--substeps", "--tasks", "charger", "--task-steps", "3", "--repeats", "2",
                 "--out", str(out)])
    assert code in (0, None)
    record = json.loads(out.read_text())
    r = record["results"]["charger"]
    assert r["control_steps"] == 3 and r["repeats"] == 2
    assert r["env_substeps_per_s"] > 0 and r["raw_mj_step_per_s"] > 0
    assert r["ratio_min"] <= r["ratio"] <= r["ratio_max"]
    assert "| charger | 3 x 2 |" in capsys.readouterr().out


def test_perf_substeps_names_an_unknown_task(capsys):
    try:
        code = main(["perf", "--substeps", "--tasks", "no-such-task"])
    except SystemExit as e:
        code = e.code
    assert code not in (0, None)
    assert "no-such-task" in capsys.readouterr().err
