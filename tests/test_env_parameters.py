"""`--env NAME=VALUE` takes only the parameters a task's environment declares (`PARAMETERS`, EnvParameter), with the
types and ranges its __init__ enforces, checked before any work (issue 21)."""

import inspect
import json
import math

import numpy as np
import pytest

import phaforce_bench.app.collect as collect_app
import phaforce_bench.core.policy as policy_module
from phaforce_bench.app.cli import main
from phaforce_bench.core.registry import get_task
from phaforce_bench.lib.spec import EnvParameter, Phase, TaskSpec, declared_parameters
from robosuite_tasks.contact_env import ContactRichEnv
from robosuite_tasks.drawer.env import DrawerOpening
from robosuite_tasks.plug_in.env import USBPlugIn
from robosuite_tasks.wiping.env import Wiping

WIPE = get_task("wipe-id")
PLUMBING = {"obs_mode", "ignore_done", "robots", "seed", "control_freq", "reward_shaping", "use_camera_obs",
            "has_renderer", "has_offscreen_renderer", "renderer", "camera_names", "camera_size", "camera_heights",
            "camera_widths", "render_camera", "render_quality"}


def no_work(*args, **kwargs):
    raise AssertionError("work started before the bad --env was refused")


def run(argv, capsys):
    """(exit status, stderr lines) of the command line."""
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    return code, capsys.readouterr().err.strip().splitlines()


# ------------------------------------------------------------------ EnvParameter
def test_a_parameter_types_json_values_and_refuses_the_rest():
    length = EnvParameter("length", float, 0.0, 0.1, "m", "how long")
    assert length.parse(0) == 0.0 and isinstance(length.parse(0), float) and length.parse(np.float32(0.05)) > 0
    for bad in ("abc", "0.05", math.nan, math.inf, True, 0.2, -0.01, None, [0.05]):
        with pytest.raises(ValueError, match=r"length=.*: expected a float in \[0, 0.1\] \(m\); how long"):
            length.parse(bad)
    steps = EnvParameter("steps", int, low=1)
    assert steps.parse(12) == 12 and steps.parse(12.0) == 12 and isinstance(steps.parse(12.0), int)
    for bad in (0, -1, 1.5, True, "12", math.nan):
        with pytest.raises(ValueError, match="steps=.*: expected an int >= 1"):
            steps.parse(bad)
    flag = EnvParameter("flag", bool)
    assert flag.parse(True) is True and flag.parse("false") is False and flag.parse(np.bool_(True)) is True
    for bad in (1, 0, "yes", None):
        with pytest.raises(ValueError, match="flag=.*: expected a bool"):
            flag.parse(bad)
    pair = EnvParameter("sigma", float, low=0.0, size=2)
    assert pair.parse([0, 0.5]) == (0.0, 0.5) and pair.parse(np.zeros(2)) == (0.0, 0.0)
    for bad in ([0.1], [0.1, -1.0], 0.1, "ab"):
        with pytest.raises(ValueError, match="sigma=.*: expected 2 floats >= 0"):
            pair.parse(bad)
    open_low = EnvParameter("force", float, 0.0, unit="N", low_open=True)
    assert open_low.describe() == "float > 0 (N)" and open_low.parse(1e-9) == 1e-9
    with pytest.raises(ValueError):
        open_low.parse(0.0)
    with pytest.raises(ValueError, match="kind"):
        EnvParameter("name", str)


# ------------------------------------------------------------------ the task's check
@pytest.mark.parametrize("value", [-1, 0, 1.5])
def test_a_horizon_below_one_step_or_not_whole_is_refused(value):
    with pytest.raises(ValueError, match=rf"^--env horizon={value}: expected an int >= 1 \(control steps\)"):
        WIPE.check_env_overrides({"horizon": value})


@pytest.mark.parametrize("key, value", [("obs_mode", "image"), ("ignore_done", True)])
def test_a_protocol_keyword_is_refused_naming_it_and_listing_what_the_task_takes(key, value):
    with pytest.raises(ValueError) as e:
        WIPE.check_env_overrides({key: value, "horizon": 20})
    text = str(e.value)
    assert text.startswith(f"--env {key}={value!r}: task 'wipe-id' (environment Wiping) has no parameter '{key}'")
    assert "it takes: board_raise: float in [0, 0.1] (m);" in text and "horizon: int >= 1 (control steps)" in text


@pytest.mark.parametrize("value", ["abc", "nan", math.nan, 0.1 + 1e-9, -0.01])
def test_a_board_raise_that_is_no_height_in_range_is_refused(value):
    with pytest.raises(ValueError, match=r"^--env board_raise=.*: expected a float in \[0, 0.1\] \(m\)"):
        WIPE.check_env_overrides({"board_raise": value})


@pytest.mark.filterwarnings("ignore:Mean of empty slice")  # a 2-step wipe has no force metrics
def test_valid_values_come_back_typed_and_are_recorded_typed(tmp_path):
    from phaforce_bench.app.evaluate import evaluate
    from tests.test_evaluate import HoverPolicy

    typed = WIPE.check_env_overrides({"board_raise": 0, "horizon": 2.0, "observe_board_height": "false"})
    assert typed == {"board_raise": 0.0, "horizon": 2, "observe_board_height": False}
    assert type(typed["board_raise"]) is float and type(typed["horizon"]) is int
    evaluate(HoverPolicy(), WIPE, trials=1, seed=0, jsonl=tmp_path / "e.jsonl", log=lambda *a: None,
             env_overrides={"board_raise": 0, "horizon": 2})
    recorded = json.loads((tmp_path / "e.summary.json").read_text())["run"]["env_overrides"]
    assert recorded == {"board_raise": 0.0, "horizon": 2} and type(recorded["board_raise"]) is float
    assert json.loads((tmp_path / "e.jsonl").read_text().splitlines()[0])["length"] == 2  # the horizon was applied


def test_no_task_declares_a_protocol_or_plumbing_keyword():
    from phaforce_bench.core.registry import task_names

    for name in task_names():
        assert not PLUMBING & set(get_task(name).env_parameters()), name


def test_an_env_class_declaring_no_parameters_takes_no_env_keys():
    spec = TaskSpec(name="lift", env="Lift", phases=(Phase("lift"),), labeller=lambda s, g: None, expert=None,
                    horizon=10)
    assert spec.env_parameters() == []
    with pytest.raises(ValueError, match="takes no --env keys \\(declare PARAMETERS on Lift to vary them\\)"):
        spec.check_env_overrides({"horizon": 12})
    assert spec.check_env_overrides({}) == {}


def test_a_subclass_declaration_replaces_its_bases_and_adds_to_them():
    class Narrow(Wiping):
        PARAMETERS = (EnvParameter("board_raise", float, 0.0, 0.05, "m"),)

    declared = declared_parameters(Narrow)
    assert declared["board_raise"].high == 0.05 and "horizon" in declared and "erase_force_threshold" in declared
    with pytest.raises(ValueError, match="board_raise"):
        Narrow.check_parameter("board_raise", 0.08)


# ------------------------------------------------------------------ one range: the declaration is what __init__ checks
def _bounds(parameter):
    """(a value at a closed bound, values just outside each finite bound)."""
    if parameter.kind is int:
        inside = parameter.low if parameter.low > -math.inf else parameter.high
        return inside, [v for v in (parameter.low - 1, parameter.high + 1) if math.isfinite(v)]
    inside = parameter.high if not parameter.high_open else parameter.low
    outside = [np.nextafter(parameter.low, -math.inf)] if parameter.low > -math.inf else []
    if parameter.high < math.inf:
        outside.append(np.nextafter(parameter.high, math.inf))
    if parameter.low_open:
        outside.append(parameter.low)
    return inside, outside


@pytest.mark.parametrize("env_class, name", [(ContactRichEnv, "horizon"), (Wiping, "board_raise"),
                                             (USBPlugIn, "clearance"), (DrawerOpening, "jam_force"),
                                             (DrawerOpening, "success_opening")])
def test_the_declared_range_is_the_one_the_env_enforces(env_class, name):
    import robosuite

    parameter = declared_parameters(env_class)[name]
    inside, outside = _bounds(parameter)
    env = robosuite.make(env_class.__name__, robots="Rizon4s", obs_mode="state", camera_names=(), **{name: inside})
    env.close()
    for value in outside:
        with pytest.raises(ValueError, match=f"^{name}="):
            robosuite.make(env_class.__name__, robots="Rizon4s", obs_mode="state", camera_names=(), **{name: value})


@pytest.mark.parametrize("env_class", [ContactRichEnv, Wiping, USBPlugIn, DrawerOpening])
def test_every_declared_parameter_defaults_inside_its_declaration(env_class):
    declared = declared_parameters(env_class)
    for klass in env_class.__mro__:
        init = klass.__dict__.get("__init__")
        for name, p in (inspect.signature(init).parameters.items() if init else ()):
            if name in declared and p.default not in (inspect.Parameter.empty, None):
                declared[name].parse(p.default)


# ------------------------------------------------------------------ the commands refuse it first, in one line
def test_eval_refuses_a_bad_env_before_it_reads_the_checkpoint(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(policy_module, "load_policy", no_work)
    code, err = run(["eval", "--checkpoint", str(tmp_path / "missing.pt"), "--task", "wipe-id",
                     "--env", "horizon=-1"], capsys)
    assert code == 2 and len(err) == 1
    assert err[0].startswith("phaforce-bench eval: error: --env horizon=-1: expected an int >= 1")
    assert "missing.pt" not in err[0] and "checkpoint" not in err[0]


def test_collect_refuses_an_undeclared_env_key_before_any_episode(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(collect_app, "_worker_init", no_work)
    out = tmp_path / "d.hdf5"
    code, err = run(["collect", "--task", "table-press", "--episodes", "1", "--out", str(out),
                     "--env", "obs_mode=image"], capsys)
    assert code == 2 and len(err) == 1
    assert "--env obs_mode='image'" in err[0] and "no parameter 'obs_mode'" in err[0] and "horizon: int" in err[0]
    assert not out.exists() and not (tmp_path / "d.hdf5.episodes").exists()


def test_a_diagnostic_refuses_a_bad_env_before_it_reads_the_checkpoint(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(policy_module, "load_policy", no_work)
    code, err = run(["diag", "trace-wipe", "--checkpoint", str(tmp_path / "missing.pt"), "--task", "wipe-id",
                     "--env", "board_raise=abc"], capsys)
    assert code == 2 and len(err) == 1 and "--env board_raise='abc': expected a float in [0, 0.1] (m)" in err[0]


def test_collect_records_the_typed_env_and_resumes_only_with_the_same(tmp_path):
    from phaforce_bench.core.dataset import DatasetError, read_metadata

    out = tmp_path / "d.hdf5"
    collect_app.collect("table-press", 1, out, keep_failures=True, env_overrides={"horizon": 3.0}, progress=False,
                        log=lambda *a: None)
    assert read_metadata(out)["env_args"]["env_kwargs"] == {"obs_mode": "state", "horizon": 3}
    with pytest.raises(DatasetError, match="environment arguments"):
        collect_app.collect("table-press", 2, out, keep_failures=True, env_overrides={"horizon": 4},
                            progress=False, log=lambda *a: None)
