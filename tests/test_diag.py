"""The diagnostics (`phaforce-bench diag NAME`) run end to end on smoke-profile runs and write the rows they print.

Two smoke runs serve them all: PhaForce on wipe-id and RDP on usb (two demonstrations, 20 training steps each). The
policies act badly; what is checked is the rows' shape and the quantities' ranges. Episodes end after a few
control steps (--env horizon=N) so the file stays short.
"""

import json
import math

import numpy as np
import pytest

from phaforce_bench.app.cli import main as cli
from tests.conftest import hold_action
from tests.conftest import run as run_env

HORIZON = 30  # control steps per episode here (the tasks' own horizon is 720)
SHORT = ["--env", f"horizon={HORIZON}"]


@pytest.fixture(scope="module")
def wipe(smoke_run):
    return smoke_run("phaforce", "wipe-id")


@pytest.fixture(scope="module")
def usb(smoke_run):
    return smoke_run("rdp", "usb")


def diag(tmp_path, *argv):
    """Run `phaforce-bench diag ARGV --out rows.json`; the JSON it wrote."""
    out = tmp_path / "rows.json"
    assert cli(["diag", *argv, "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_seeds_option_reads_ranges_and_lists_and_names_itself_when_wrong(capsys):
    from phaforce_bench.app.diag.probe import seed_list

    assert seed_list("1000-1002,1007") == [1000, 1001, 1002, 1007]
    for bad in ("1000-", "10-5", "1000,1000", "a"):
        with pytest.raises(SystemExit) as e:
            cli(["diag", "trace-wipe", "--checkpoint", "x.pt", "--task", "wipe-id", "--seeds", bad])
        assert e.value.code == 2
        assert "argument --seeds" in capsys.readouterr().err


def test_env_option_refuses_a_parameter_the_task_lacks(wipe, capsys):
    run, _ = wipe
    argv = ["diag", "trace-wipe", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id", "--env", "socket_offset=1"]
    assert cli(argv) == 2
    assert "--env" in capsys.readouterr().err


def test_probe_hook_sees_every_control_step_once(wipe):
    # cap-cues indexes its per-call records by control step: one policy.correct call per step, in order
    from phaforce_bench.app.diag.probe import Probe

    run, _ = wipe
    probe = Probe(run / "policy.pt", "wipe-id", {"horizon": 12})
    probe.on_correct(lambda obs, slow_action, chunk_index, chunk: chunk_index)
    ep, rec = probe.episode(1000)
    assert len(probe.steps) == ep.length == 12
    assert probe.steps == rec["chunk_index"]
    probe.close()


def test_trace_wipe_one_row_per_seed_with_milestones_inside_the_episode(wipe, tmp_path, capsys):
    run, _ = wipe
    out = diag(tmp_path, "trace-wipe", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id",
               "--seeds", "1000-1001", *SHORT)
    assert out["diagnostic"] == "trace-wipe"
    assert [r["seed"] for r in out["rows"]] == [1000, 1001]
    for r in out["rows"]:
        assert r["length"] == HORIZON
        for key in ("held_at", "pressed_at", "erased_50_at", "erased_95_at", "lifted_after_wiping_at"):
            assert -1 <= r[key] < HORIZON
        assert [s["t"] for s in r["trace"]] == [0, 24]  # once a second
        assert all(0 < f < HORIZON for f in r["gripper_flips"])
        assert all(0 < loss["t"] < HORIZON for loss in r["grip_losses"])
        assert all(0.0 <= s["erased"] <= 1.0 and s["F_n"] >= 0.0 for s in r["trace"])
        assert all("command_depth_cm" in s for s in r["trace"])
        assert r["strokes"]["pressing_steps"] >= 0
    assert out["summary"]["trials"] == 2 and out["summary"]["successes"] == sum(r["success"] for r in out["rows"])
    assert capsys.readouterr().out.count("board-frame TCP") == 4
    # the intervention on a board that is not raised shifts nothing: the same episodes
    (tmp_path / "shifted").mkdir()
    shifted = diag(tmp_path / "shifted", "trace-wipe", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id",
                   "--seeds", "1000-1001", "--board-at-demo-height", *SHORT)
    assert shifted["rows"] == out["rows"]


def test_stroke_figures_tell_a_held_back_stroke_from_a_stalled_command():
    from phaforce_bench.app.diag.wiping import STALLED_SPEED, stroke_figures

    dt, T = 1 / 24, 120
    t = np.arange(T) * dt
    force = np.full(T, 10.0)
    force[:24] = 0.0  # a second in the air: not a pressing step
    # the TCP sweeps along x at 2 cm/s, 1 cm under its command, which leads it by 1.5 cm
    tcp = np.column_stack((0.02 * t, np.zeros(T), np.full(T, 0.83)))
    cmd = tcp + [0.015, 0.0, -0.01]
    f = stroke_figures(tcp, cmd, force, dt)
    assert f["pressing_steps"] == T - 24 - 6  # the last window's steps have no speed
    assert abs(f["tcp_speed_cm_s"] - 2.0) < 1e-9 and abs(f["command_speed_cm_s"] - 2.0) < 1e-9
    assert abs(f["command_lead_cm"] - 1.5) < 1e-9 and abs(f["command_depth_cm"] - 1.0) < 1e-9
    assert f["F_n"] == 10.0 and f["stalled_share"] == 0.0
    # held back: the command runs on, the TCP stays; a stalled command: both stay
    held = stroke_figures(np.repeat(tcp[:1], T, axis=0), cmd, force, dt)
    assert held["stalled_share"] == 1.0 and held["command_speed_cm_s"] > 100 * STALLED_SPEED
    still = stroke_figures(np.repeat(tcp[:1], T, axis=0), np.repeat(cmd[:1], T, axis=0), force, dt)
    assert still["stalled_share"] == 1.0 and still["command_speed_cm_s"] == 0.0
    assert stroke_figures(tcp, cmd, np.zeros(T), dt) == {"pressing_steps": 0}


def test_grip_losses_are_releases_that_last():
    from phaforce_bench.app.diag.wiping import grip_losses

    held = np.array([0, 1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0, 0], bool)
    # step 3: out for one step; step 7: out for three; step 11: out for the episode's last two, a loss however long
    assert grip_losses(held, lasting=1) == [3, 7, 11]
    assert grip_losses(held, lasting=3) == [7, 11]
    assert grip_losses(held, lasting=4) == [11]
    assert grip_losses(np.ones(5, bool), lasting=1) == []


def test_edge_crossing_counts_the_band_outside_the_board_and_its_lowest_tcp():
    from phaforce_bench.app.diag.wiping import EDGE_BAND, edge_crossing

    half, pos = (0.14, 0.10), (0.05, -0.05, 0.81)
    # A carry from 20.5 cm off the board's centre to it, 1 cm and 1 mm lower per step. Along the board's y axis the
    # band is 10-15 cm (steps 6-10); along its x axis 14-19 cm (steps 2-6); a quarter turn of the board swaps them.
    off = 0.205 - 0.01 * np.arange(21)
    z = 0.90 - 0.001 * np.arange(21)
    along_y = np.column_stack((np.full(21, pos[0]), pos[1] + off, z))
    assert EDGE_BAND == 0.05
    assert edge_crossing(along_y, pos, 0.0, half) == (5, pytest.approx(z[10]))
    along_x = np.column_stack((pos[0] + off, np.full(21, pos[1]), z))
    assert edge_crossing(along_x, pos, 0.0, half) == (5, pytest.approx(z[6]))
    assert edge_crossing(along_x, pos, np.pi / 2, half) == (5, pytest.approx(z[10]))
    steps, low = edge_crossing(along_y + (0.0, 1.0, 0.0), pos, 0.0, half)  # a metre away: never at the edge
    assert steps == 0 and math.isnan(low)


def test_command_flips_split_at_the_levels_midpoint():
    from phaforce_bench.app.diag.wiping import command_flips

    levels = (0.08, 0.0)
    # a close and a reopening; a width near the midpoint counts by its side
    assert command_flips([0.08, 0.079, 0.0, 0.001, 0.0, 0.08], levels) == [2, 5]
    assert command_flips([0.08, 0.041, 0.039, 0.041], levels) == [2, 3]
    assert command_flips([0.0] * 4, levels) == []


def test_diverge_finds_no_difference_where_the_settings_are_the_same(wipe, tmp_path, capsys):
    run, _ = wipe
    out = diag(tmp_path, "diverge", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id", "--seeds", "1000",
               "--against", "board_raise=0", *SHORT)
    (row,) = out["rows"]
    assert row["first_difference"] == -1 and row["differ"] == [] and row["a"] == row["b"]
    assert row["a"]["length"] == HORIZON and out["against"] == {"board_raise": 0.0}
    assert "never differ" in capsys.readouterr().out


def test_diverge_names_an_against_key_the_task_lacks(wipe, capsys):
    run, _ = wipe
    assert cli(["diag", "diverge", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id",
                "--against", "socket_offset=0.003"]) == 2
    err = capsys.readouterr().err
    assert "--against socket_offset=0.003" in err and "board_raise" in err


def test_first_difference_is_the_first_step_any_signal_or_action_differs():
    from types import SimpleNamespace

    from phaforce_bench.app.diag.diverge import first_difference

    T = 6
    base = {"tcp_pose": np.zeros((T, 7)), "wrench": np.zeros((T, 6)), "gripper_width": np.zeros((T, 1))}

    def episode(changes=()):
        signals = {k: v.copy() for k, v in base.items()}
        actions = np.zeros((T, 8))
        for key, t, value in changes:
            (actions if key == "action" else signals[key])[t] = value
        return SimpleNamespace(signals=signals, actions=actions, length=T)

    a = episode()
    assert first_difference(a, episode(), 1e-6) == (-1, [])
    assert first_difference(a, episode([("wrench", 4, 1.0), ("action", 3, 1.0)]), 1e-6) == (3, ["action"])
    both = episode([("wrench", 2, 1.0), ("tcp_pose", 2, 1e-3)])
    assert first_difference(a, both, 1e-6) == (2, ["tcp_pose", "wrench"])
    assert first_difference(a, both, 1e-2) == (2, ["wrench"])  # under the tolerance: equal
    shorter = SimpleNamespace(signals={k: v[:3] for k, v in base.items()}, actions=np.zeros((3, 8)), length=3)
    assert first_difference(shorter, episode([("wrench", 4, 1.0)]), 1e-6) == (-1, [])  # the common length


def test_contact_differences_keep_pairs_that_only_one_has_or_that_press_harder():
    from phaforce_bench.app.diag.diverge import MIN_CONTACT_FORCE, contact_differences

    a = {"pad|sponge": 10.0, "sponge|table": 2.0, "finger|board": 5.0}
    b = {"pad|sponge": 10.2, "sponge|table": 9.0, "sponge|riser": 3.0}
    assert MIN_CONTACT_FORCE == 0.5
    assert contact_differences(a, b) == {"finger|board": (5.0, 0.0), "sponge|riser": (0.0, 3.0),
                                         "sponge|table": (2.0, 9.0)}
    assert contact_differences(a, a) == {}


def test_contacts_name_the_pair_and_its_normal_force():
    from phaforce_bench.app.diag.diverge import contacts
    from phaforce_bench.core.registry import get_task

    env = get_task("wipe-id").make_env("state")
    try:
        env.reset(seed=0)
        run_env(env, hold_action(env, width=0.08), 12)  # half a second: the sponge settles on the table
        found = contacts(env.sim.model._model, env.sim.data._data, min_force=0.0)
        (pair,) = [k for k in found if "sponge" in k and "table" in k]  # the sponge rests on the table
        assert found[pair] == pytest.approx(0.018 * 9.81, rel=0.3)  # its weight, 18 g
        assert pair not in contacts(env.sim.model._model, env.sim.data._data)  # under MIN_CONTACT_FORCE
    finally:
        env.close()


def test_trace_fast_one_row_per_board_height_and_seed(wipe, tmp_path):
    run, _ = wipe
    out = diag(tmp_path, "trace-fast", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id",
               "--board-raise", "0,0.02", "--seeds", "1000", "--steps", "0-9", *SHORT)
    assert [(r["board_raise"], r["seed"]) for r in out["rows"]] == [(0.0, 1000), (0.02, 1000)]
    for r in out["rows"]:
        assert [s["t"] for s in r["steps"]] == [0, 4, 8]  # the window, one row per plan
        assert all(s["believed"] in ("pick", "approach", "wiping", "done") for s in r["steps"])
        # the heights of the slow plan's command and of the TCP (m): the robot starts above the table, ~1 m up
        assert all(0.5 < s["slow_z"] < 1.5 and 0.5 < s["tcp_z"] < 1.5 for s in r["steps"])
        assert 0 <= r["pressing_steps"] <= HORIZON
        if r["pressing_steps"]:
            assert 0.0 <= r["contact_prob"] <= 1.0 and 0.0 <= r["at_bound"] <= 1.0 and r["F_n"] > 3.0


def test_trace_fast_refuses_the_board_height_in_env(wipe, capsys):
    run, _ = wipe
    argv = ["diag", "trace-fast", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id", "--env", "board_raise=0.02"]
    assert cli(argv) == 2
    assert "--board-raise" in capsys.readouterr().err


def test_cap_cues_probes_cap_on_the_pressing_steps(wipe, tmp_path):
    run, _ = wipe
    out = diag(tmp_path, "cap-cues", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id",
               "--board-raise", "0.02", "--seeds", "1000", *SHORT)
    (r,) = out["rows"]
    assert (r["board_raise"], r["seed"]) == (0.02, 1000) and 0 <= r["pressing_steps"] <= HORIZON
    if r["pressing_steps"]:
        assert all(0.0 <= r[k] <= 1.0 for k in ("contact_prob", "contact_prob_no_force", "contact_prob_demo_height"))


def test_cue_probe_reads_force_and_height_edits_as_cap_does(wipe):
    # the real frame's p_c is the very p_t^c the policy acted on (the executor's record of policy.correct)
    from phaforce_bench.app.diag.cap_cues import CueProbe
    from phaforce_bench.app.diag.probe import Probe

    run, _ = wipe
    probe = Probe(run / "policy.pt", "wipe-id", {"horizon": 6})
    cues = CueProbe(probe.policy)
    cues.board_raise = 0.02
    probe.on_correct(cues)
    _, rec = probe.episode(1000)
    real = np.array([s[0] for s in probe.steps])
    np.testing.assert_allclose(real, np.array(rec["contact_prob"], dtype=float), atol=1e-6)
    assert all(0.0 <= p <= 1.0 for s in probe.steps for p in s)
    probe.close()


def test_cap_cues_refuses_a_policy_without_cap(usb, capsys):
    run, _ = usb
    assert cli(["diag", "cap-cues", "--checkpoint", str(run / "policy.pt"), "--task", "usb", "--seeds", "1000"]) == 2
    assert "CAP" in capsys.readouterr().err


def test_trace_seated_first_seating_inside_the_episode(usb, tmp_path):
    run, _ = usb
    out = diag(tmp_path, "trace-seated", "--checkpoint", str(run / "policy.pt"), "--task", "usb", "--seeds", "1000",
               *SHORT)
    (r,) = out["rows"]
    assert r["seed"] == 1000 and -1 <= r["first_seated"] < HORIZON
    if r["first_seated"] < 0:  # never seated: no post-seating force, no summary
        assert r["F_z_median_after"] is None and out["summary"] is None
    else:
        assert r["F_z_min_after"] <= r["F_z_median_after"] and out["summary"]["seated"] == 1


def test_trace_gripper_holds_a_close_against_the_demo_of_the_same_seed(wipe, tmp_path):
    run, data = wipe
    out = diag(tmp_path, "trace-gripper", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id",
               "--data", str(data), "--seeds", "0", *SHORT)  # seed 0 is demo_0's
    (r,) = out["rows"]
    assert r["seed"] == 0
    if r["close"] is not None:
        assert 0 <= r["close"]["step"] < HORIZON and r["demo"] == "demo_0" and r["distance_mm"] >= 0
    # the expert picks the sponge: both demonstrations close, with the sponge between the pads
    assert [e["demo"] for e in out["experts"]] == ["demo_0", "demo_1"]
    assert all(e["close"]["step"] > 0 and e["close"]["width_after"] > 0.005 for e in out["experts"])


def test_trace_gripper_names_a_missing_dataset(wipe, tmp_path, capsys):
    run, _ = wipe
    argv = ["diag", "trace-gripper", "--checkpoint", str(run / "policy.pt"), "--task", "wipe-id",
            "--data", str(tmp_path / "none.hdf5")]
    assert cli(argv) == 2
    assert "--data" in capsys.readouterr().err


def test_openloop_gripper_one_row_per_demo_and_step_with_one_width_per_sample(wipe, tmp_path):
    run, data = wipe
    out = diag(tmp_path, "openloop-gripper", "--checkpoint", str(run / "policy.pt"), "--data", str(data),
               "--demos", "demo_0", "demo_1", "--steps", "0", "40", "--samples", "2", "--inference-steps", "2")
    assert [(r["demo"], r["t"]) for r in out["rows"]] == [("demo_0", 0), ("demo_0", 40), ("demo_1", 0), ("demo_1", 40)]
    for r in out["rows"]:
        assert len(r["sampled_width_min"]) == 2 and all(math.isfinite(w) for w in r["sampled_width_min"])
        assert 0.0 <= r["demo_width_min"] <= 0.1  # the expert's width commands (m)


def _sweep_record(seed, success, phase, metrics, task="wipe-id"):
    return {"seed": seed, "success": success, "phase_reached": phase, "metrics": metrics,
            "run": {"method": "phaforce", "task": task, "checkpoint": "results/runs/phaforce_wipe-id/policy.pt"}}


def _write_trials(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    path.with_name(path.name.replace(".jsonl", ".summary.json")).write_text(json.dumps({"run": rows[0]["run"]}))


def test_sweep_failures_counts_a_zero_cell_and_reruns_its_half_erased_trial(wipe, tmp_path):
    run, _ = wipe
    results = tmp_path / "results"
    (results / "runs").mkdir(parents=True)
    (results / "runs" / "phaforce_wipe-id").symlink_to(run)
    failed = [_sweep_record(1000, False, "wiping", {"wiping_score": 0.5, "mean_normal_force": 20.0,
                                                    "over_pressure_ratio": 0.1}, task="wipe-ood"),
              _sweep_record(1001, False, "pick", {"wiping_score": 0.0, "mean_normal_force": 0.0,
                                                  "over_pressure_ratio": 0.0}, task="wipe-ood")]
    solved = [_sweep_record(1000, True, "done", {"wiping_score": 1.0})]
    # only the cell without a success is listed; the 0.03 point is the run's Wipe-OOD evaluation (same_as.json)
    _write_trials(results / "sweeps" / "board_raise=0" / "eval_phaforce_wipe-id.jsonl", solved)
    _write_trials(results / "eval" / "eval_phaforce_wipe-ood.jsonl", failed)
    (results / "sweeps" / "board_raise=0.03").mkdir()
    (results / "sweeps" / "board_raise=0.03" / "same_as.json").write_text(
        json.dumps({"wipe-id": {"source": "wipe-ood", "methods": ["phaforce"]}}))
    out = diag(tmp_path, "sweep-failures", "--results", str(results), "--rerun", "1", "--env", "horizon=12")
    (r,) = out["rows"]
    assert (r["value"], r["method"], r["run"], r["task"], r["trials"]) == (0.03, "phaforce", "phaforce_wipe-id",
                                                                          "wipe-id", 2)
    assert r["phase_reached"] == {"wiping": 1, "pick": 1}
    assert (r["trials_pressing"], r["mean_F_n"], r["half_erased_failed"]) == (1, 20.0, 1)
    (rerun,) = r["reruns"]
    assert rerun["seed"] == 1000 and 0.0 <= rerun["erased"] <= 1.0 and -1 <= rerun["last_held"] < 12


def test_rdp_held_wrench_writes_an_evaluation_record_of_its_seeds(usb, tmp_path):
    run, _ = usb
    records = tmp_path / "diagnostics"
    out = diag(tmp_path, "rdp-held-wrench", "--checkpoint", str(run / "policy.pt"), "--task", "usb",
               "--seeds", "1000", "--records", str(records), *SHORT)
    assert [r["seed"] for r in out["rows"]] == [1000]
    summary = json.loads((records / "eval_rdp_held_wrench_usb.summary.json").read_text())
    assert summary["variant"] == "rdp_held_wrench" and summary["results"]["trials"] == 1
    assert summary["run"]["env_overrides"] == {"horizon": HORIZON}


def test_rdp_held_wrench_refuses_another_method_and_a_gap_in_the_seeds(wipe, usb, capsys):
    argv = ["diag", "rdp-held-wrench", "--task", "wipe-id", "--checkpoint", str(wipe[0] / "policy.pt")]
    assert cli([*argv, "--seeds", "1000"]) == 2
    assert "--checkpoint" in capsys.readouterr().err
    assert cli([*argv, "--seeds", "1000,1002"]) == 2
    assert "--seeds" in capsys.readouterr().err


def test_pb_isolation_learned_learned_rebuilds_phaforce_trial_by_trial(wipe, tmp_path):
    # Slow and Fast of the same run composed back: the same policy, so the same episode as PhaForce itself
    from phaforce_bench.app.evaluate import evaluate
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    run, _ = wipe
    records = tmp_path / "diagnostics"
    out = diag(tmp_path, "pb-isolation", "--task", "wipe-id", "--runs", str(run.parent), "--seeds", "1000",
               "--variants", "slow_learned_fast_learned", "--records", str(records), *SHORT)
    assert [(r["variant"], r["seed"]) for r in out["rows"]] == [("slow_learned_fast_learned", 1000)]
    variant = json.loads((records / "eval_slow_learned_fast_learned_wipe-id.jsonl").read_text())
    spec = get_task("wipe-id")
    policy, _ = load_policy(run / "policy.pt", task=spec)
    reference = tmp_path / "phaforce.jsonl"
    evaluate(policy, spec, trials=1, seed=1000, jsonl=reference, env_overrides={"horizon": HORIZON}, log=lambda *a: 0)
    plain = json.loads(reference.read_text())
    assert (variant["success"], variant["length"], variant["metrics"]) == (plain["success"], plain["length"],
                                                                          plain["metrics"])


def test_pb_isolation_table_reads_the_records_and_marks_missing_ones(tmp_path, capsys):
    results = tmp_path / "results"
    (results / "diagnostics").mkdir(parents=True)
    (results / "eval_phaforce_usb.summary.json").write_text(json.dumps({"results": {"successes": 10, "trials": 20}}))
    assert cli(["diag", "pb-isolation", "--table", "usb", "--results", str(results),
                "--records", str(results / "diagnostics")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[2] == "| learned | learned (PhaForce) | 10/20 |"
    assert lines[3] == "| learned | uniform | - |"
    assert cli(["diag", "pb-isolation", "--table", "usb", "--task", "usb"]) == 2


def test_teacher_gains_replays_the_demonstrations_with_the_teachers_scaled_and_zero_gain_is_refused(tmp_path, capsys):
    """On table-press (press at 10 N; the teacher tracks F_z* = -10 N): the scaled replays are scored like the
    validity check's, one row per factor, and a factor that is not > 0 is named before any episode."""
    rows = diag(tmp_path, "teacher-gains", "--task", "table-press", "--scales", "0.5,1", "--seeds", "0")
    assert list(rows["results"]) == ["0.5", "1"]
    for fig in rows["results"].values():
        assert 0.0 <= fig["success_rate"] <= 1.0
    assert "| x 0.5 |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        cli(["diag", "teacher-gains", "--task", "table-press", "--scales", "0,1"])
    assert "every factor must be a finite number > 0" in capsys.readouterr().err


def test_a_scaled_teacher_is_the_teacher_times_the_factor_in_every_phase():
    from phaforce_bench.core.registry import get_task
    from phaforce_bench.core.teacher_replay import scaled_teachers

    spec = get_task("wipe-ood")
    half = scaled_teachers(spec, 0.5)
    wrench = np.array([1.0, -2.0, -20.0, 0.1, 0.2, 0.3])
    for p, q in zip(spec.phases, half.phases):
        assert (p.teacher is None) == (q.teacher is None) and p.subspace == q.subspace
        if p.teacher is not None:
            np.testing.assert_allclose(q.teacher(wrench), 0.5 * p.teacher(wrench))
