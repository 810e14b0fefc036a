"""Bad input, tried as a new user would: each gets exit status 2 and a message naming what was wrong,
and nothing already written is touched."""

import json

import numpy as np
import pytest

from baselines.dp.configuration_dp import DPConfig
from baselines.dp.modeling_dp import DiffusionPolicy
from phaforce_bench.app.cli import main
from phaforce_bench.app.evaluate import evaluate
from phaforce_bench.core.policy import apply_profile, save_policy
from phaforce_bench.core.registry import get_task
from tests import reach_task  # noqa: F401  (registers table-reach)

SHAPES = {"wrench_hist": (36, 6), "proprio": (9,), "object_state": (3,)}  # s_t without the width (the default)


def run(argv, capsys):
    code = main(argv)
    return code, capsys.readouterr().err


def untrained_checkpoint(path, task):
    policy = DiffusionPolicy(apply_profile(DPConfig(), "smoke"), SHAPES, get_task(task))
    # Actions near the table-press start pose (TCP down): an untrained net's chunks stay in this box.
    near_start = np.array([0.15, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0])
    actions = near_start + 0.005 * np.random.default_rng(0).uniform(0, 1, size=(50, 10))
    policy.fit_normalizer({"action": actions,
                           "proprio": np.zeros((50, 9)), "wrench": np.zeros((50, 6)),
                           "object_state": np.zeros((50, 3))})
    save_policy(policy, path)
    return path


@pytest.fixture
def earlier_results(tmp_path):
    jsonl, summary = tmp_path / "eval.jsonl", tmp_path / "eval.summary.json"
    jsonl.write_text('{"trial": 0, "success": true}\n')
    summary.write_text('{"results": {"successes": 1}}\n')
    return jsonl, summary


@pytest.mark.parametrize("trials", ["0", "-1", "two"])
def test_eval_with_a_bad_trial_count_exits_2_and_leaves_earlier_results_whole(trials, earlier_results, tmp_path,
                                                                              capsys):
    jsonl, summary = earlier_results
    before = jsonl.read_bytes(), summary.read_bytes()
    ckpt = untrained_checkpoint(tmp_path / "p.pt", "table-press")
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "--checkpoint", str(ckpt), "--task", "table-press", "--trials", trials, "--out", str(jsonl)])
    assert exit_info.value.code == 2 and "--trials" in capsys.readouterr().err
    assert (jsonl.read_bytes(), summary.read_bytes()) == before


def test_evaluate_refuses_zero_trials_before_touching_any_file(earlier_results, tmp_path):
    jsonl, summary = earlier_results
    before = jsonl.read_bytes(), summary.read_bytes()
    policy = DiffusionPolicy(apply_profile(DPConfig(), "smoke"), SHAPES, get_task("table-press"))
    with pytest.raises(ValueError, match="trials=0: expected an integer >= 1"):
        evaluate(policy, get_task("table-press"), trials=0, jsonl=jsonl)
    assert (jsonl.read_bytes(), summary.read_bytes()) == before


def test_a_failed_evaluation_leaves_earlier_results_whole(earlier_results, tmp_path, monkeypatch):
    jsonl, summary = earlier_results
    before = jsonl.read_bytes(), summary.read_bytes()
    policy = DiffusionPolicy(apply_profile(DPConfig(), "smoke"), SHAPES, get_task("table-press"))

    def crash(*args, **kwargs):
        raise RuntimeError("killed mid-trial")

    monkeypatch.setattr("phaforce_bench.app.evaluate.run_episode", crash)
    with pytest.raises(RuntimeError):
        evaluate(policy, get_task("table-press"), trials=2, jsonl=jsonl, log=lambda *a: None)
    assert (jsonl.read_bytes(), summary.read_bytes()) == before


@pytest.mark.parametrize("argv, option", [
    (["train", "--method", "dp", "--task", "usb", "--data", "x.hdf5", "--steps", "0", "--out", "r"], "--steps"),
    (["collect", "--task", "table-press", "--seed", "-5", "--out", "d.hdf5"], "--seed"),
    (["collect", "--task", "table-press", "--episodes", "0", "--out", "d.hdf5"], "--episodes"),
    (["collect", "--task", "table-press", "--workers", "0", "--out", "d.hdf5"], "--workers"),
    (["eval", "--checkpoint", "p.pt", "--task", "usb", "--seed", "1.5"], "--seed"),
    (["validity", "--episodes", "-3"], "--episodes"),
])
def test_a_bad_count_or_seed_exits_2_naming_the_option(argv, option, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2 and option in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # nothing was created


def _unwritable_outs(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return [(str(a_file / "below" / "out"), "is a file, not a directory"),
            ("/proc/phaforce-bench/out", "is not writable")]


@pytest.mark.parametrize("case", [0, 1])
def test_an_unwritable_out_is_named_before_any_work(case, tmp_path, capsys):
    out, reason = _unwritable_outs(tmp_path)[case]
    ckpt = untrained_checkpoint(tmp_path / "p.pt", "table-press")
    for argv in (["collect", "--task", "table-press", "--episodes", "1", "--out", out + ".hdf5"],
                 ["eval", "--checkpoint", str(ckpt), "--task", "table-press", "--trials", "1", "--out", out + ".jsonl"],
                 ["train", "--method", "dp", "--task", "table-press", "--data", "missing.hdf5", "--out", out],
                 ["validity", "--tasks", "table-press", "--episodes", "1", "--out", out + ".json"],
                 ["plot", "--checkpoint", str(ckpt), "--task", "table-press", "--out", out + ".png"]):
        code, err = run(argv, capsys)
        assert code == 2 and "cannot write --out" in err and reason in err, (argv, err)
        assert "Traceback" not in err


def test_the_force_figure_of_a_checkpoint_without_a_phase_predictor_is_refused(tmp_path, capsys):
    ckpt = untrained_checkpoint(tmp_path / "p.pt", "table-press")
    code, err = run(["plot", "--checkpoint", str(ckpt), "--task", "table-press", "--out", str(tmp_path / "f.png")],
                    capsys)
    assert code == 2 and "dp has no contact-aware phase predictor" in err and "Traceback" not in err
    assert not (tmp_path / "f.png").exists()


def test_a_checkpoint_is_not_evaluated_on_a_task_with_other_phases(tmp_path, capsys):
    ckpt = untrained_checkpoint(tmp_path / "p.pt", "table-press")
    code, err = run(["eval", "--checkpoint", str(ckpt), "--task", "table-reach", "--trials", "1",
                     "--out", str(tmp_path / "e.jsonl")], capsys)
    assert code == 2 and "trained for task 'table-press'" in err and "'table-reach'" in err
    assert not (tmp_path / "e.jsonl").exists()


def test_the_checkpoint_records_its_task_and_load_policy_rebuilds_it(tmp_path):
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.policy.checkpoint import read_checkpoint

    ckpt = untrained_checkpoint(tmp_path / "p.pt", "table-press")
    assert read_checkpoint(ckpt)["task"] == {"name": "table-press", "version": "1",
                                             "phases": ["approach", "press", "done"], "subspaces": [[], ["z"], []]}
    policy, _ = load_policy(ckpt)
    assert policy.task is get_task("table-press")


def test_wipe_ood_may_run_a_wipe_id_policy_and_trains_on_wipe_id_demos():
    wipe_id, wipe_ood = get_task("wipe-id"), get_task("wipe-ood")
    wipe_ood.check_policy_task(wipe_id.signature())  # same phases and subspaces: allowed
    assert wipe_ood.demo_task == "wipe-id" and wipe_id.demo_task == "wipe-id"
    with pytest.raises(ValueError, match="trained for task 'usb'"):
        get_task("drawer").check_policy_task(get_task("usb").signature())


def test_the_eval_record_names_method_profile_task_checkpoint_and_code(tmp_path):
    from phaforce_bench.core.policy import load_policy

    ckpt = untrained_checkpoint(tmp_path / "p.pt", "table-press")
    policy, meta = load_policy(ckpt, task="table-press")
    evaluate(policy, get_task("table-press"), trials=1, jsonl=tmp_path / "e.jsonl", checkpoint=ckpt,
             meta={"profile": "smoke"}, log=lambda *a: None)
    row = json.loads((tmp_path / "e.jsonl").read_text().splitlines()[0])
    summary = json.loads((tmp_path / "e.summary.json").read_text())
    assert row["run"] == summary["run"]
    record = summary["run"]
    for key in ("method", "profile", "task", "train_task", "checkpoint", "checkpoint_sha256", "config_hash",
                "code_version", "obs_mode", "executor", "run_id"):
        assert record.get(key) is not None, key
    assert record["method"] == "dp" and record["train_task"] == "table-press" and record["profile"] == "smoke"
    assert record["executor"]["latency_steps"] == 3
    assert not list(tmp_path.glob(".*partial"))


def test_a_config_override_of_an_unknown_field_or_a_bad_value_exits_2_naming_it(tmp_path, capsys):
    data = tmp_path / "none.hdf5"
    code, err = run(["train", "--method", "dp", "--task", "table-press", "--data", str(data), "--out", str(tmp_path / "r"),
                     "--set", "gripper_obs=bits"], capsys)
    assert code == 2 and "gripper_obs='bits'" in err
    code, err = run(["train", "--method", "dp", "--task", "table-press", "--data", str(data), "--out", str(tmp_path / "r"),
                     "--set", "no_such_field=3"], capsys)
    assert code == 2 and "no_such_field" in err


def test_a_proprio_shape_that_disagrees_with_gripper_obs_is_refused_naming_both():
    config = apply_profile(DPConfig(), "smoke")  # gripper_obs="none": s_t is 9-D
    with pytest.raises(ValueError, match=r"shapes\['proprio'\]=\(10,\): expected \(9,\) with gripper_obs='none'"):
        DiffusionPolicy(config, {**SHAPES, "proprio": (10,)})
    from dataclasses import replace
    with pytest.raises(ValueError, match=r"expected \(10,\) with gripper_obs='width'"):
        DiffusionPolicy(replace(config, gripper_obs="width"), SHAPES)


def test_perf_corrector_of_a_method_without_a_corrector_names_it(capsys):
    code, err = run(["perf", "--corrector", "--methods", "dp"], capsys)
    assert code == 2 and "'dp' has no corrector" in err


@pytest.mark.parametrize("argv, message", [
    (["--tasks", "usbb"], "unknown task 'usbb': expected one of"),
    (["--methods", "dpp"], "unknown method 'dpp': expected one of"),
    (["--profile", "fast"], "--profile 'fast': expected one of ['cpu', 'paper', 'quick']"),
    (["--sweep", "board_raise"], "--sweep 'board_raise': expected PARAM=V1,V2"),
    (["--sweep", "friction=1,2"], "--sweep friction: no task of the run takes it"),
])
def test_run_names_a_bad_task_method_profile_or_sweep_before_any_work(argv, message, tmp_path, capsys):
    code, err = run(["run", *argv, "--out", str(tmp_path / "study")], capsys)
    assert code == 2 and message in err
    assert not (tmp_path / "study").exists()
