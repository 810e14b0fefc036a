"""Records are validated where they are read: `tables` and `leaderboard` on a bad summary or trials file exit 2
with a message naming the file and the field, not a traceback from deep inside a table."""

import json

import pytest

from phaforce_bench.app.cli import main

RUN = {"method": "dp", "profile": "cpu", "task": "charger", "task_version": "1", "executor_version": 2}
RESULTS = {"task": "charger", "trials": 2, "successes": 1, "success_rate": 0.5, "metrics": {},
           "failures_by_phase_reached": {}}


def write_summary(folder, name="eval_dp_charger", run=None, results=None, text=None):
    path = folder / f"{name}.summary.json"
    record = {"run": RUN if run is None else run, "results": RESULTS if results is None else results}
    path.write_text(json.dumps(record) if text is None else text)
    return path


def write_trials(folder, lines, name="eval_dp_charger"):
    (folder / f"{name}.jsonl").write_text("\n".join(lines) + "\n")
    return write_summary(folder, name)


def refused(capsys, verb, folder, *words):
    """`verb` on `folder` exits 2 with a message naming each of `words` (the file, the field)."""
    capsys.readouterr()
    assert main([verb, str(folder)]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err, err
    assert "Traceback" not in err
    return err


GOOD_LINE = json.dumps({"trial": 0, "seed": 1000, "success": True, "run": RUN})


@pytest.mark.parametrize("line, field", [
    ("42", "not a trial"),
    (json.dumps({"trial": 0, "seed": 1000, "run": RUN}), "success is missing"),
    (json.dumps({"trial": 0, "seed": 1000, "success": "yes", "run": RUN}), "success is 'yes'"),
    (json.dumps({"trial": 0, "seed": "1000", "success": True, "run": RUN}), "seed is '1000'"),
    (json.dumps({"trial": 0, "success": True, "run": RUN}), "seed is missing"),
    (json.dumps({"trial": 0, "seed": 1, "success": True, "run": [1, 2]}), "run is [1, 2]"),
    ('{"trial": 0, "seed": 10', "not a JSON line"),  # a torn last line
])
def test_a_trials_line_that_is_not_a_trial_is_named_by_file_line_and_field(tmp_path, capsys, line, field):
    write_trials(tmp_path, [GOOD_LINE, line])
    refused(capsys, "tables", tmp_path, "eval_dp_charger.jsonl: line 2", field)


@pytest.mark.parametrize("run, results, field", [
    (RUN, {**RESULTS, "trials": "2"}, "results.trials is '2'"),
    (RUN, {**RESULTS, "trials": 0, "successes": 0}, "results.trials is 0"),
    (RUN, {**RESULTS, "trials": True}, "results.trials is True"),
    (RUN, {k: v for k, v in RESULTS.items() if k != "trials"}, "results.trials is missing"),
    (RUN, {**RESULTS, "successes": 3}, "results.successes is 3"),
    (RUN, {**RESULTS, "successes": -1}, "results.successes is -1"),
    (RUN, {**RESULTS, "successes": 1.0}, "results.successes is 1.0"),
    (RUN, "null", "results is None"),
    ([1, 2], RESULTS, "run is [1, 2]"),
    ({k: v for k, v in RUN.items() if k != "method"}, RESULTS, "run.method is missing"),
    ({**RUN, "task": 3}, RESULTS, "run.task is 3"),
])
@pytest.mark.parametrize("verb", ["tables", "leaderboard"])
def test_a_summary_that_is_not_a_record_is_named_by_file_and_field(tmp_path, capsys, verb, run, results, field):
    write_summary(tmp_path, text=json.dumps({"run": run, "results": None if results == "null" else results}))
    refused(capsys, verb, tmp_path, "eval_dp_charger.summary.json", field)


@pytest.mark.parametrize("verb", ["tables", "leaderboard"])
def test_a_truncated_summary_is_named(tmp_path, capsys, verb):
    text = json.dumps({"run": RUN, "results": RESULTS})
    write_summary(tmp_path, text=text[: len(text) // 2])
    refused(capsys, verb, tmp_path, "eval_dp_charger.summary.json", "not a readable summary JSON")


@pytest.mark.parametrize("key, label, what", [("task_version", "task", "'charger'"),
                                              ("executor_version", "executor", "'executor'")])
def test_tables_refuse_records_of_different_task_or_executor_versions_as_the_leaderboard_does(tmp_path, capsys, key,
                                                                                               label, what):
    write_summary(tmp_path, "eval_phaforce_wo_pb_charger", run={**RUN, "method": "phaforce_wo_pb"})
    write_summary(tmp_path, "eval_phaforce_charger", run={**RUN, "method": "phaforce", key: "3"})
    err = refused(capsys, "tables", tmp_path, "cannot merge", f"{label} {what} is version")
    assert "eval_phaforce_wo_pb_charger.summary.json" in err and "eval_phaforce_charger.summary.json" in err


@pytest.mark.parametrize("verb", ["tables", "leaderboard"])
def test_records_of_protocol_v3_and_of_the_state_at_the_horizon_are_not_merged(tmp_path, capsys, verb):
    v3 = {"success_hold_steps": 12, "early_stop": True}
    write_summary(tmp_path, "eval_dp_charger", run={**RUN, "protocol": v3})
    write_summary(tmp_path, "eval_phaforce_charger", run={**RUN, "method": "phaforce",
                                                           "protocol": {**v3, "early_stop": False}})  # --no-early-stop
    refused(capsys, verb, tmp_path, "cannot merge: the trials counted success held 12 steps, ending the episode",
            "and the state at the horizon", "eval_phaforce_charger.summary.json")


def test_tables_of_a_run_folder_read_its_eval_folder_and_an_unknown_profile_names_those_present(tmp_path, capsys):
    (tmp_path / "eval").mkdir()
    write_summary(tmp_path / "eval")
    assert main(["tables", str(tmp_path), "--out", str(tmp_path / "tables")]) == 0
    assert "| DP | 50 [" in capsys.readouterr().out and (tmp_path / "tables" / "main.md").exists()
    assert main(["tables", str(tmp_path), "--profile", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert "'nosuch'" in err and "['cpu']" in err


# ---------------------------------------------------------------- other inputs read before any work
@pytest.mark.parametrize("payload, key", [({}, "method"), ({"method": "dp"}, "config"),
                                          ({"method": "dp", "config": {}, "shapes": [1]}, "shapes")])
def test_a_checkpoint_with_the_format_but_not_the_payload_is_named_by_its_missing_key(tmp_path, capsys, payload, key):
    import torch

    from phaforce_bench.core.policy.checkpoint import FORMAT

    path = tmp_path / "policy.pt"
    torch.save({"format": FORMAT, **payload}, path)
    capsys.readouterr()
    assert main(["eval", "--checkpoint", str(path), "--task", "charger", "--trials", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{path}: a {FORMAT} checkpoint whose {key!r} is " in err and "Traceback" not in err


def test_tables_out_naming_an_existing_file_is_refused_before_any_record_is_read(tmp_path, capsys):
    (tmp_path / "tables.md").write_text("mine")
    assert main(["tables", str(tmp_path / "nothing-here"), "--out", str(tmp_path / "tables.md")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "tables.md is a file, not a directory" in err
    assert (tmp_path / "tables.md").read_text() == "mine"


@pytest.mark.parametrize("key, value", [("betas", [0.9, "x"]), ("cameras", ["wrist", 3]), ("unet_down_dims", [8, 1.5])])
def test_a_tuple_set_value_with_an_element_of_the_wrong_type_is_refused(key, value):
    from baselines.dp.configuration_dp import DPConfig
    from phaforce_bench.app.train import check_overrides

    with pytest.raises(ValueError, match=rf"--set {key}=.*DPConfig.{key} holds (float|str|int)s .*got {value[1]!r}"):
        check_overrides(DPConfig, {key: value})
    check_overrides(DPConfig, {"betas": [0.9, 1], "cameras": ["wrist"], "unet_down_dims": [8, 16]})  # ints are numbers


def test_validity_refuses_episodes_whose_last_seed_is_out_of_range_before_any_episode(capsys):
    from phaforce_bench.app.options import MAX_SEED

    assert main(["validity", "--tasks", "charger", "--seed", str(MAX_SEED), "--episodes", "2"]) == 2
    err = capsys.readouterr().err
    assert "--seed" in err and str(MAX_SEED + 1) in err


def test_executor_v2_records_of_methods_without_a_residual_corrector_carry_over_to_v3(tmp_path, capsys):
    from phaforce_bench.core.versions import comparable_versions

    for method in ("dp", "dp_force", "rdp", "phaforce_wo_fast"):  # nothing they execute changed in version 3
        assert comparable_versions({**RUN, "method": method, "executor_version": 2}, "executor_version") == {"2", "3"}
    for method in ("phaforce", "phaforce_wo_pb", "phaforce_wo_ori", "someone-elses-method"):
        assert comparable_versions({**RUN, "method": method, "executor_version": 2}, "executor_version") == {"2"}
    assert comparable_versions({**RUN, "executor_version": 1}, "executor_version") == {"1"}  # 1 -> 2 changed all
    assert comparable_versions({**RUN, "task_version": "2"}, "task_version") == {"2"}
    # DP's version-2 trials merge with PhaForce's of version 2 and of version 3, not the two PhaForce sets together
    write_summary(tmp_path, "eval_dp_charger")
    write_summary(tmp_path, "eval_phaforce_charger", run={**RUN, "method": "phaforce", "executor_version": 3})
    assert main(["tables", str(tmp_path), "--out", str(tmp_path / "t")]) == 0
    write_summary(tmp_path, "eval_phaforce_wo_pb_charger", run={**RUN, "method": "phaforce_wo_pb"})
    refused(capsys, "tables", tmp_path, "cannot merge", "executor 'executor' is version")


def test_the_machine_line_names_the_cpus_family_model_and_stepping_beside_its_name(tmp_path):
    """A virtual machine may call CPUs of two generations both "AMD EPYC"; their trained weights differ, so a
    record names the numbers that tell them apart (the first processor's block)."""
    from phaforce_bench.lib.machine import cpu_model

    block = ("processor\t: {}\nvendor_id\t: AuthenticAMD\ncpu family\t: {}\nmodel\t\t: 2\nmodel name\t: AMD EPYC\n"
             "stepping\t: 1\n")
    info = tmp_path / "cpuinfo"
    info.write_text(block.format(0, 26) + "\n" + block.format(1, 25))
    assert cpu_model(info) == "AMD EPYC (family 26, model 2, stepping 1)"
    info.write_text("model name\t: Some CPU\n")
    assert cpu_model(info) == "Some CPU"
