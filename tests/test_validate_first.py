"""Bad input refused before any work (issue 21): each exits with status 2 naming the option, and no episode or
training runs before the error."""

import pytest

import phaforce_bench.app.collect as collect_app
import phaforce_bench.app.evaluate as evaluate_app
import phaforce_bench.app.train as train_app
from phaforce_bench.app.cli import main
from phaforce_bench.app.options import MAX_SEED
from tests.test_bad_input import untrained_checkpoint


def no_work(*args, **kwargs):
    raise AssertionError("work started before the bad input was refused")


@pytest.fixture
def checkpoint(tmp_path):
    return untrained_checkpoint(tmp_path / "p.pt", "table-press")


def run(argv, capsys):
    """(exit status, stderr) of the command line, argparse's SystemExit included."""
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("video", ["x.xyz", "x", "trial.avi"])
def test_eval_refuses_a_video_format_it_cannot_write_before_the_first_trial(video, checkpoint, tmp_path, capsys,
                                                                            monkeypatch):
    monkeypatch.setattr(evaluate_app, "run_episode", no_work)
    code, err = run(["eval", "--checkpoint", str(checkpoint), "--task", "table-press", "--trials", "1",
                     "--video", str(tmp_path / video), "--out", str(tmp_path / "e.jsonl")], capsys)
    assert code == 2 and "--video" in err and ".mp4" in err and ".gif" in err
    assert not (tmp_path / "e.jsonl").exists()


def test_evaluate_refuses_a_video_format_before_the_env(checkpoint, tmp_path, monkeypatch):
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    spec = get_task("table-press")
    policy, _ = load_policy(checkpoint, task=spec)
    monkeypatch.setattr(evaluate_app, "_make_env", no_work)
    with pytest.raises(ValueError, match="--video"):
        evaluate_app.evaluate(policy, spec, trials=1, video=str(tmp_path / "v.webm"), log=lambda *a: None)


@pytest.mark.parametrize("argv", [["plot", "--checkpoint", "p.pt", "--task", "table-press", "--out", "f.png"],
                                  ["collect", "--task", "table-press", "--out", "d.hdf5"],
                                  ["eval", "--checkpoint", "p.pt", "--task", "table-press"]])
@pytest.mark.parametrize("seed", ["99999999999999999999", str(MAX_SEED + 1), "-1"])
def test_a_seed_out_of_range_exits_2_naming_seed(argv, seed, capsys):
    code, err = run(argv + ["--seed", seed], capsys)
    assert code == 2 and "argument --seed" in err


def test_the_largest_seed_parses(capsys):
    from phaforce_bench.app.cli import build_parser

    args = build_parser(["plot"]).parse_args(["plot", "--checkpoint", "p.pt", "--task", "t", "--out", "f.png",
                                              "--seed", str(MAX_SEED)])
    assert args.seed == MAX_SEED


def test_eval_refuses_trials_whose_last_seed_is_out_of_range(checkpoint, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(evaluate_app, "run_episode", no_work)
    code, err = run(["eval", "--checkpoint", str(checkpoint), "--task", "table-press", "--trials", "10",
                     "--seed", str(MAX_SEED - 5), "--out", str(tmp_path / "e.jsonl")], capsys)
    assert code == 2 and "--seed" in err and str(MAX_SEED - 9) in err  # the largest --seed for 10 trials


def test_collect_refuses_attempts_whose_last_seed_is_out_of_range(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(collect_app, "collect", no_work)
    code, err = run(["collect", "--task", "table-press", "--episodes", "2", "--seed", str(MAX_SEED - 1),
                     "--out", str(tmp_path / "d.hdf5")], capsys)
    assert code == 2 and "--seed" in err


def train_argv(tmp_path, *sets):
    return (["train", "--method", "dp", "--task", "table-press", "--data", str(tmp_path / "missing.hdf5"),
             "--profile", "smoke", "--out", str(tmp_path / "run")] + [a for s in sets for a in ("--set", s)])


@pytest.mark.parametrize("setting, expected", [("d_model=abc", "int"), ("d_model=1.5", "int"),
                                               ("lr=fast", "float"), ("d_model=true", "int"),
                                               ("unet_down_dims=32", "tuple"), ("obs_mode=3", "str")])
def test_train_refuses_a_set_value_of_the_wrong_type(setting, expected, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(train_app, "train", no_work)
    code, err = run(train_argv(tmp_path, setting), capsys)
    key = setting.split("=")[0]
    assert code == 2 and "--set" in err and key in err and expected in err
    assert not (tmp_path / "run").exists()


def test_train_refuses_an_unknown_set_key_naming_the_known_ones(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(train_app, "train", no_work)
    code, err = run(train_argv(tmp_path, "d_modle=64"), capsys)
    assert code == 2 and "--set" in err and "d_modle" in err and "d_model" in err and "train_steps" in err


def test_set_values_of_the_right_type_pass_the_check():
    from baselines.dp.configuration_dp import DPConfig

    train_app.check_overrides(DPConfig, {"d_model": 64, "lr": 1, "unet_down_dims": [8, 16, 32],
                                         "gripper_obs": "none", "train_steps": 30})


def test_collect_warns_when_workers_exceed_the_cores(tmp_path, capsys, monkeypatch):
    calls = []
    monkeypatch.setattr(collect_app, "collect", lambda *a, **k: calls.append(k))
    monkeypatch.setattr(collect_app.os, "cpu_count", lambda: 2)
    code, err = run(["collect", "--task", "table-press", "--episodes", "1", "--workers", "8",
                     "--out", str(tmp_path / "d.hdf5")], capsys)
    assert code == 0 and calls and calls[0]["workers"] == 8  # warned, not capped
    assert "warning" in err and "--workers 8" in err and "2 cores" in err and "slower" in err


def test_collect_does_not_warn_within_the_cores(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(collect_app, "collect", lambda *a, **k: None)
    monkeypatch.setattr(collect_app.os, "cpu_count", lambda: 2)
    code, err = run(["collect", "--task", "table-press", "--episodes", "1", "--workers", "2",
                     "--out", str(tmp_path / "d.hdf5")], capsys)
    assert code == 0 and "warning" not in err


def test_ctrl_c_during_collect_exits_130_in_one_line_and_leaves_no_empty_dataset(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(collect_app, "rollout_expert", interrupted)
    out = tmp_path / "d.hdf5"
    code, err = run(["collect", "--task", "table-press", "--episodes", "2", "--out", str(out)], capsys)
    assert code == 130
    assert err.strip().splitlines()[-1] == "phaforce-bench collect: interrupted" and "Traceback" not in err
    assert not out.exists() and not (tmp_path / "d.hdf5.episodes").exists()


def test_run_warns_when_workers_exceed_the_cores(tmp_path, capsys, monkeypatch):
    import os

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    code, err = run(["run", "--profile", "quick", "--workers", "4", "--dry-run", "--out", str(tmp_path / "r")], capsys)
    assert code == 0 and "run: warning: --workers 4" in err and "2 cores" in err
