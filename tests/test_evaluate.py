"""`phaforce-bench eval`'s engine: per-trial JSONL, the summary, and where failures stop."""

import json

import numpy as np
import pytest
import torch

from phaforce_bench.app.evaluate import evaluate
from phaforce_bench.core.policy import Policy, PolicyConfig
from phaforce_bench.core.registry import get_task, register_method
from phaforce_tiny_task.env import TablePress

SPEC = get_task("table-press")


class HoverPolicy(Policy):
    """Holds the start pose: never touches the table, so every trial fails in 'approach'."""

    name = "test-hover"

    def __init__(self):
        super().__init__(PolicyConfig(obs_mode="state", gripper_obs="width"), {})  # s_t[9]: the width

    def plan(self, obs_seq):
        pose = obs_seq["proprio"][-1]
        return np.tile(np.array([*pose[:3], 1.0, 0.0, 0.0, 0.0, pose[9]]), (16, 1))


def quiet(*args, **kwargs):
    pass


@register_method
class NoisyPress(Policy):
    """Goes down from the start pose by a depth drawn from the global torch RNG (as a diffusion planner draws its
    noise): short of the table, onto it or into it, so a trial's outcome depends on its seed. Registered, so a
    worker process can rebuild it from a checkpoint."""

    name = "test-noisy-press"

    def __init__(self, config=None, shapes=None, task=None):
        super().__init__(config or PolicyConfig(obs_mode="state", gripper_obs="width"), shapes or {}, task)
        self.target = None

    def reset(self):
        self.target = None

    def plan(self, obs_seq):
        if self.target is None:
            pose = obs_seq["proprio"][-1]
            self.target = np.array([*pose[:2], pose[2] - 0.06 - 0.06 * float(torch.rand(())), 1.0, 0, 0, 0, 0])
        return np.tile(self.target, (16, 1))


def test_trials_in_worker_processes_give_the_records_of_one_process(tmp_path):
    """eval --workers: the rows come back in seed order and equal one process's, line for line (each trial is
    seeded on its own); a worker rebuilds the task by its registered name (here from this module, as --import)."""
    one, two = tmp_path / "one.jsonl", tmp_path / "two.jsonl"
    evaluate(NoisyPress(task=SPEC), SPEC, trials=3, seed=7, jsonl=one, log=quiet)
    said = []
    evaluate(NoisyPress(task=SPEC), SPEC, trials=3, seed=7, jsonl=two, log=said.append, workers=2,
             imports=("tests.test_evaluate",))
    lines = [json.loads(x) for x in one.read_text().splitlines()]
    assert two.read_text() == one.read_text() and [r["seed"] for r in lines] == [7, 8, 9]
    assert len({(r["success"], r["length"]) for r in lines}) == 3  # the seeds matter: not a constant
    assert [s.split(":")[0] for s in said if s.startswith("trial")] == ["trial 0 (seed 7)", "trial 1 (seed 8)",
                                                                         "trial 2 (seed 9)"]
    import runpy  # `python -m phaforce_bench eval --workers 2` (the runner's form): a worker re-imports the main
    runpy.run_module("phaforce_bench.__main__", run_name="__mp_main__")  # module as __mp_main__; no second command

    from dataclasses import replace  # a task changed in this process cannot be rebuilt by name in a worker

    changed = replace(SPEC, version=f"{SPEC.version}-changed")
    with pytest.raises(ValueError, match="the task registered as 'table-press' in a worker process is not the one"):
        evaluate(NoisyPress(task=changed), changed, trials=2, seed=7, log=quiet, workers=2,
                 imports=("tests.test_evaluate",))


def test_each_trial_is_a_jsonl_line_and_a_failure_names_the_phase_it_stopped_in(tmp_path):
    path = tmp_path / "eval.jsonl"
    summary = evaluate(HoverPolicy(), SPEC, trials=2, seed=7, jsonl=path, log=quiet)
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["seed"] for r in rows] == [7, 8] and [r["trial"] for r in rows] == [0, 1]
    for r in rows:
        assert not r["success"] and r["length"] == SPEC.horizon and r["termination_reason"] == "horizon"
        assert r["phase_reached"] == "approach" and r["failure_reason"] == "horizon in phase 'approach'"
    assert summary["successes"] == 0 and summary["success_rate"] == 0.0
    assert summary["failures_by_phase_reached"] == {"approach": 2}
    assert 0.0 <= summary["wilson95"][0] < summary["wilson95"][1] < 0.9


def test_a_resumed_evaluation_reuses_the_finished_trials_and_equals_an_uninterrupted_one(tmp_path):
    straight = tmp_path / "straight.jsonl"
    evaluate(HoverPolicy(), SPEC, trials=3, seed=7, jsonl=straight, log=quiet)
    lines = straight.read_text().splitlines()
    resumed = tmp_path / "resumed.jsonl"
    partial = tmp_path / ".resumed.jsonl.partial"  # what a run killed during trial 2 leaves, torn last line included
    partial.write_text(lines[0] + "\n" + lines[1] + "\n" + lines[2][:40])
    said = []
    evaluate(HoverPolicy(), SPEC, trials=3, seed=7, jsonl=resumed, log=said.append, resume=True)
    assert resumed.read_text() == straight.read_text() and not partial.exists()
    assert said[0].startswith("resuming after 2 finished trials") and sum("trial" in s for s in said) == 1 + 1
    # a commit between the two sessions: the code version is recorded, not part of the run's identity
    import phaforce_bench.app.records as records_module

    partial.write_text(lines[0] + "\n")
    said = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(records_module, "code_version", lambda: "0.1.0+0000000")
        evaluate(HoverPolicy(), SPEC, trials=2, seed=7, jsonl=resumed, log=said.append, resume=True)
    rows = [json.loads(x) for x in resumed.read_text().splitlines()]
    assert said[0].startswith("resuming after 1 finished trials")
    assert rows[0]["run"]["code_version"] != rows[1]["run"]["code_version"] == "0.1.0+0000000"  # each its own
    assert rows[0]["run"]["run_id"] == rows[1]["run"]["run_id"]
    # the progress of another evaluation (other seeds) is not reused
    partial.write_text(lines[0] + "\n")
    said = []
    evaluate(HoverPolicy(), SPEC, trials=1, seed=100, jsonl=resumed, log=said.append, resume=True)
    assert "starting over" in said[0] and [json.loads(x)["seed"] for x in resumed.read_text().splitlines()] == [100]


@pytest.mark.parametrize("bad", ["42", '{"run": "zzz"}', '{"seed": 7, "trial": 0}', "{torn in the middle"])
def test_a_malformed_progress_file_is_set_aside_with_a_warning_and_the_evaluation_redone(tmp_path, bad):
    """A progress line that is not a trial (not only a torn last line) would fail every rerun: it is moved aside,
    said, and the trials run again, giving the straight run's records."""
    straight = tmp_path / "straight.jsonl"
    evaluate(HoverPolicy(), SPEC, trials=2, seed=7, jsonl=straight, log=quiet)
    resumed = tmp_path / "resumed.jsonl"
    partial = tmp_path / ".resumed.jsonl.partial"
    partial.write_text(bad + "\n" + straight.read_text().splitlines()[1] + "\n")
    said = []
    evaluate(HoverPolicy(), SPEC, trials=2, seed=7, jsonl=resumed, log=said.append, resume=True)
    assert resumed.read_text() == straight.read_text() and not partial.exists()
    aside = list(tmp_path.glob(".resumed.jsonl.partial.malformed-*"))
    assert len(aside) == 1 and aside[0].read_text().startswith(bad)
    assert said[0].startswith(f"warning: {partial}: line 1: ") and aside[0].name in said[0]


def test_environment_overrides_are_applied_recorded_and_checked(tmp_path):
    import pytest

    summary = evaluate(HoverPolicy(), SPEC, trials=1, seed=3, jsonl=tmp_path / "e.jsonl", log=quiet,
                       env_overrides={"perception_noise": [0.0, 0.0]})
    record = json.loads((tmp_path / "e.summary.json").read_text())["run"]
    assert record["env_overrides"] == {"perception_noise": [0.0, 0.0]} and summary["trials"] == 1
    with pytest.raises(ValueError, match="has no parameter 'board_raise'; it takes: .*perception_noise"):
        evaluate(HoverPolicy(), SPEC, trials=1, jsonl=tmp_path / "f.jsonl", env_overrides={"board_raise": 0.01})


def test_the_video_shows_the_three_cameras_with_the_phase_and_the_force_under_them(tmp_path):
    from phaforce_bench.reporting.video import BAND, annotated_frames, write_video

    rng = np.random.default_rng(0)
    images = {c: rng.integers(0, 255, (3, 32, 40, 3), dtype=np.uint8) for c in ("wrist", "left", "right")}
    frames = annotated_frames(images, ["approach", "wiping", "wiping"], np.array([0.0, -12.0, -30.0]),
                              ["approach", "approach", "wiping"])
    assert len(frames) == 3 and frames[0].shape == (32 + BAND, 3 * 40, 3)
    np.testing.assert_array_equal(frames[1][:32, 40:80], images["left"][1])  # the cameras side by side, untouched
    red = (frames[2][32 + 20:32 + 30, 80:] == [220, 60, 50]).all(-1).sum()
    green = (frames[1][32 + 20:32 + 30, 80:] == [80, 170, 90]).all(-1).sum()
    assert red > 0 and green > 0  # 30 N draws an over-pressure bar, 12 N a normal one
    write_video(tmp_path / "v.gif", frames, fps=24)
    write_video(tmp_path / "v.mp4", frames, fps=24)  # H.264 through imageio-ffmpeg
    assert (tmp_path / "v.gif").stat().st_size > 1000 and (tmp_path / "v.mp4").stat().st_size > 1000


def test_eval_video_of_the_first_trial(tmp_path):
    evaluate(HoverPolicy(), SPEC, trials=1, seed=3, video=tmp_path / "first.gif", video_size=32, log=quiet)
    import imageio.v2 as imageio

    frames = imageio.mimread(tmp_path / "first.gif")
    assert len(frames) == SPEC.horizon and frames[0].shape[1] == 3 * 32


class PressPolicy(HoverPolicy):
    """Descends from the start pose into the table, so the wrench and the contact carry real numbers."""

    def plan(self, obs_seq):
        chunk = super().plan(obs_seq)
        chunk[:, 2] -= 0.01 * np.arange(1, 17)
        return chunk


def test_rendering_the_cameras_changes_nothing_in_the_episode():
    """run --video renders each evaluation's first trial again: the video shows the trial the records count."""
    from phaforce_bench.lib.constants import DEFAULT_CAMERAS
    from phaforce_bench.core.executor import run_episode

    episodes = []
    for cameras in ({}, {"camera_names": DEFAULT_CAMERAS, "camera_size": 32}):
        env = SPEC.make_env("state", **cameras)
        try:
            episodes.append(run_episode(env, SPEC, PressPolicy(), seed=5, record_images=bool(cameras))[0])
        finally:
            env.close()
    plain, rendered = episodes
    assert rendered.images and not plain.images
    assert np.abs(plain.signals["wrench"][:, 2]).max() > 1.0  # it pressed
    assert set(plain.signals) == set(rendered.signals)
    for key in plain.signals:
        np.testing.assert_array_equal(plain.signals[key], rendered.signals[key], err_msg=key)
    assert (plain.success, plain.length) == (rendered.success, rendered.length)


def test_the_code_version_is_dirty_for_changed_code_not_for_results_or_docs(tmp_path):
    import subprocess

    from phaforce_bench.lib.version import describe_checkout

    def git(*args):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=tmp_path, check=True,
                       capture_output=True)
    assert describe_checkout(tmp_path) is None  # not a checkout
    for name in ("pkg/code.py", "results/cpu/run.json", "README.md"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("0\n")
    git("init", "-q")
    git("add", ".")
    git("commit", "-qm", "c")
    commit = describe_checkout(tmp_path / "pkg")
    assert commit and not commit.endswith("-dirty")
    (tmp_path / "results" / "cpu" / "run.json").write_text("1\n")  # a run writing its record into the checkout
    (tmp_path / "README.md").write_text("1\n")
    assert describe_checkout(tmp_path / "pkg") == commit
    (tmp_path / "pkg" / "code.py").write_text("1\n")
    assert describe_checkout(tmp_path / "pkg") == commit + "-dirty"


class UnstableTablePress(TablePress):
    """The tiny task whose state blows up at the fifth control step of every episode."""

    def _post_action(self, action):
        if self.timestep == 5:
            self.sim.data.qvel[:] = np.nan
        return super()._post_action(action)


def test_an_unstable_trial_is_a_failure_with_its_reason_and_the_evaluation_goes_on(tmp_path, monkeypatch):
    from dataclasses import replace

    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning log (MUJOCO_LOG.TXT) to the cwd
    spec = replace(SPEC, name="table-press-unstable-eval", env="tests.test_evaluate:UnstableTablePress")
    summary = evaluate(HoverPolicy(), spec, trials=2, seed=7, jsonl=tmp_path / "u.jsonl", log=quiet)
    rows = [json.loads(line) for line in (tmp_path / "u.jsonl").read_text().splitlines()]
    assert [r["seed"] for r in rows] == [7, 8] and summary["trials"] == 2 and summary["successes"] == 0
    for r in rows:
        assert not r["success"] and r["termination_reason"].startswith("sim_instability") and r["length"] < 10
        assert r["failure_reason"].startswith("sim_instability")


# ------------------------------------------------------------------------- scoring a trial, summarising the trials
def _scored_spec():
    """table-press declaring what a scored trial reads: phases from a stub labeller (the episode's geometry names
    them), a metric, failure modes and a per-step histogram of F_n over the press steps."""
    from dataclasses import replace

    from phaforce_bench.lib.spec import Milestone

    def series(evaluations, phases):
        return {"normal_force": np.array([e["normal_force"] for e, p in zip(evaluations, phases) if p == 1])}

    return replace(SPEC, name="table-press-scored",
                   labeller=lambda signals, geometry: (None, np.asarray(geometry["phases"])),
                   episode_metrics=lambda evaluations, phases: {"peak_force": max(e["normal_force"] for e in evaluations)},
                   failure_modes=("no_contact", "pressed_too_little"),
                   failure_mode=lambda evaluations, phases: "no_contact" if max(phases) == 0 else "pressed_too_little",
                   histograms={"normal_force": [0.0, 5.0, 10.0, 20.0]}, episode_series=series,
                   funnel=(Milestone("touched", lambda e: e["normal_force"] > 0), Milestone("pressed_10",
                                                                                           lambda e: e["normal_force"] > 10)))


def _episode(phases, forces, success, reason="horizon"):
    """An executor Episode as score_trial reads it: per-step evaluate() dicts, the labeller's inputs, the outcome."""
    from phaforce_bench.core.rollout import Episode

    evaluations = [{"normal_force": f, "success": success and i == len(forces) - 1} for i, f in enumerate(forces)]
    return Episode(seed=0, signals={}, actions=np.zeros((len(phases), 8)), images={}, evaluations=evaluations,
                   expert_phase=np.zeros(len(phases), int), success=success, termination_reason=reason,
                   geometry={"phases": phases}, success_step=len(phases) - 1 if success else None)


def test_a_trial_is_scored_by_the_furthest_phase_its_signals_reach():
    from phaforce_bench.core.scoring import score_trial

    spec = _scored_spec()
    row = score_trial(spec, _episode([0, 1, 1, 0], [0.0, 3.0, 12.0, 1.0], success=False), trial=2, seed=9)
    assert list(row) == ["trial", "seed", "success", "success_step", "success_at_end", "length", "termination_reason",
                         "phase_reached", "failure_reason", "failure_mode", "metrics", "histograms",
                         "funnel"]  # "run" after
    assert (row["trial"], row["seed"], row["success"], row["length"]) == (2, 9, False, 4)
    assert row["phase_reached"] == "press" and row["failure_reason"] == "horizon in phase 'press'"
    assert row["failure_mode"] == "pressed_too_little" and row["metrics"] == {"peak_force": 12.0}
    assert row["histograms"] == {"normal_force": [1, 0, 1]}  # the press steps only: 3 N and 12 N
    assert row["funnel"] == {"touched": 1, "pressed_10": 2}  # the first step each milestone held
    done = score_trial(spec, _episode([0, 1, 2], [0.0, 9.0, 0.0], success=True, reason="success"), trial=0, seed=1)
    assert done["phase_reached"] == "done" and done["failure_reason"] is None and done["failure_mode"] is None
    assert (done["success_step"], done["success_at_end"], row["success_step"], row["success_at_end"]) == \
        (2, True, None, False)
    assert done["funnel"] == {"touched": 1, "pressed_10": None}  # never above 10 N
    json.dumps(done)  # plain JSON types: a JSONL line as it is


def test_the_summary_counts_failures_by_phase_and_reads_back_through_the_tables_loaders(tmp_path):
    from phaforce_bench.app.records import TrialRecords
    from phaforce_bench.core.scoring import score_trial
    from phaforce_bench.reporting.summary import read_summary, summarise, summary_path, trials_path
    from phaforce_bench.reporting.tables import load_outcomes, load_summaries, summary_files

    spec = _scored_spec()
    episodes = [_episode([0, 0], [0.0, 0.0], False), _episode([0, 1], [0.0, 4.0], False),
                _episode([0, 1], [0.0, 15.0], False), _episode([0, 1, 2], [0.0, 8.0, 0.0], True, "success")]
    run = {"method": "test-hover", "profile": "smoke", "task": spec.name, "run_id": "r"}
    rows = [{**score_trial(spec, e, i, 100 + i), "run": run} for i, e in enumerate(episodes)]
    summary = summarise(rows, spec)
    assert (summary["trials"], summary["successes"], summary["success_rate"]) == (4, 1, 0.25)
    assert summary["failures_by_phase_reached"] == {"approach": 1, "press": 2}  # 'done': no failure, left out
    assert summary["failure_modes"] == {"no_contact": 1, "pressed_too_little": 2}
    assert summary["histograms"] == {"normal_force": {"edges": [0.0, 5.0, 10.0, 20.0], "counts": [1, 1, 1]}}
    assert summary["metrics"] == {"peak_force": (0.0 + 4.0 + 15.0 + 8.0) / 4}
    assert summary["funnel"] == {"touched": 3, "pressed_10": 1}  # trials that reached each milestone

    jsonl = tmp_path / "eval_test-hover_table-press-scored.jsonl"
    records = TrialRecords(jsonl, run, log=quiet)
    records.start([])
    for row in rows:
        records.add(row)
    assert records.partial.read_text() == "".join(json.dumps(r) + "\n" for r in rows) and not jsonl.exists()
    records.finish(rows, summary, header={"command": "test"})
    assert [json.loads(line) for line in jsonl.read_text().splitlines()] == rows and not records.partial.exists()
    assert trials_path(summary_path(jsonl)) == jsonl
    assert read_summary(summary_path(jsonl)) == (run, json.loads(json.dumps(summary)))
    assert json.loads(summary_path(jsonl).read_text())["command"] == "test"  # the header beside run and results
    files = summary_files([tmp_path])
    assert files == [summary_path(jsonl)]
    assert load_summaries(files) == {("test-hover", "smoke"): {spec.name: json.loads(json.dumps(summary))}}
    assert load_outcomes(files) == {("test-hover", "smoke"): {spec.name: {None: {100: False, 101: False, 102: False,
                                                                                103: True}}}}  # by training seed (None: not in this hand-made record)


def test_a_summary_without_its_run_record_is_refused_naming_the_file(tmp_path):
    from phaforce_bench.reporting.summary import RecordError, read_summary

    (tmp_path / "old.summary.json").write_text(json.dumps({"results": {"trials": 1}}))
    with pytest.raises(RecordError, match="old.summary.json: no run record"):
        read_summary(tmp_path / "old.summary.json")
    (tmp_path / "list.summary.json").write_text("[]")
    with pytest.raises(RecordError, match="list.summary.json: no run record"):
        read_summary(tmp_path / "list.summary.json")
