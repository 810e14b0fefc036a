"""`phaforce-bench run`: the plan covers the paper's tables, the scheduler respects dependencies, skips what is
done, goes on past a failure, and a killed run continues where it stopped."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from phaforce_bench.app.runner.plan import (ABLATIONS, RUN_PROFILES, Job, evaluations, evaluations_first, plan_jobs,
                                            resolve_profile)
from phaforce_bench.app.runner.scheduler import run_jobs
from phaforce_bench.core.registry import method_class, method_names
from phaforce_bench.reporting.tables import table_rows


def rows_of(table):
    """The project's methods (those that declare a table_order) that `table` lists, as the methods declare it."""
    return table_rows([m for m in method_names() if method_class(m).table_order is not None], table)


def test_the_cpu_plan_evaluates_every_cell_of_the_papers_tables(tmp_path):
    profile = resolve_profile("cpu")
    pairs = set(evaluations(profile))
    tasks = ("charger", "usb", "drawer", "wipe-id", "wipe-ood")
    assert {(m, t) for m in rows_of("main") for t in tasks} <= pairs  # Table "main"
    assert {(m, t) for m in rows_of("wiping") for t in ("wipe-id", "wipe-ood")} <= pairs  # the wiping tables
    assert {(m, t) for m in rows_of("ablation") for t in ("usb", "wipe-ood")} <= pairs  # Table "ablation"
    jobs = {j.name: j for j in plan_jobs(profile, tmp_path)}
    assert "collect wipe-ood" not in jobs  # Wipe-OOD is evaluated with the Wipe-ID policies (the paper's protocol)
    assert jobs["eval phaforce on wipe-ood"].needs == ("train phaforce on wipe-id",)
    assert jobs["derive phaforce_wo_fast on usb"].needs == ("train phaforce on usb",)  # not trained a second time
    assert "train phaforce_wo_fast on usb" not in jobs
    figure = jobs["plot phaforce on wipe-ood"]  # the contact / phase / F_z figure of the first trial's seed
    assert figure.needs == ("train phaforce on wipe-id",) and figure.argv[figure.argv.index("--seed") + 1] == "1000"
    # The figure proves itself done: a results folder that keeps it (and no checkpoints) does not retrain for it.
    assert figure.done == tmp_path / "plots" / "episode_phaforce_wipe-ood.png"
    assert str(figure.done) == figure.argv[figure.argv.index("--out") + 1]
    assert profile.eval_seed >= profile.demo_seed + 3 * profile.demos  # trial seeds never seed a demonstration
    assert all("--device" not in j.argv and j.gpus == 0 for j in jobs.values())  # the cpu study: CPUs only
    paper = [j for j in plan_jobs(resolve_profile("paper"), tmp_path) if j.kind == "train"]
    assert paper and all(j.argv[-2:] == ["--device", "auto"] and j.gpus == 1 for j in paper)  # one GPU each


def test_narrowing_the_run_and_bad_names(tmp_path):
    profile = resolve_profile("cpu", tasks=["usb"], methods=["dp", "phaforce_wo_pb"], trials=5, workers=1)
    assert evaluations(profile) == [("dp", "usb"), ("phaforce_wo_pb", "usb")] and profile.trials == 5
    with pytest.raises(ValueError, match="usbb"):
        resolve_profile("cpu", tasks=["usbb"])
    with pytest.raises(ValueError, match="--profile 'fast'"):
        resolve_profile("fast")
    assert set(RUN_PROFILES) == {"quick", "cpu", "paper"} and set(ABLATIONS) == set(rows_of("ablation")) - {"phaforce"}


def fake_jobs(tmp_path, fail=()):
    """a -> b -> d and a -> c: each job appends its name to order.txt and writes its done file itself."""
    def job(name, needs=()):
        return Job("train", name, [name], done=tmp_path / f"{name}.done", needs=needs)
    return [job("a"), job("b", ("a",)), job("c", ("a",)), job("d", ("b",))]


def launcher(tmp_path, fail=(), stop_at=None):
    def launch(job, logfile):
        if job.name == stop_at:
            raise KeyboardInterrupt  # the runner is killed as this job would start
        code = (f"import time; time.sleep(0.05); open({str(tmp_path / 'order.txt')!r}, 'a').write({job.name!r} + '\\n');"
                f"raise SystemExit({1 if job.name in fail else 0})")
        return subprocess.Popen([sys.executable, "-c", code], stdout=logfile, stderr=subprocess.STDOUT)
    return launch


def order(tmp_path):
    return (tmp_path / "order.txt").read_text().split()


def test_jobs_run_after_what_they_need_and_a_rerun_skips_what_is_done(tmp_path):
    jobs = fake_jobs(tmp_path)
    timing = run_jobs(jobs, tmp_path, workers=2, launch=launcher(tmp_path), log=lambda *a: None)
    ran = order(tmp_path)
    assert sorted(ran) == ["a", "b", "c", "d"] and ran[0] == "a" and ran.index("b") < ran.index("d")
    assert timing["finished"] == ["a", "b", "c", "d"] and not timing["failed"]
    assert (tmp_path / "logs" / "a.log").exists()
    again = run_jobs(jobs, tmp_path, workers=2, launch=launcher(tmp_path), log=lambda *a: None)
    assert again["skipped"] == ["a", "b", "c", "d"] and order(tmp_path) == ran  # nothing ran twice


def test_an_evaluation_that_would_leave_a_slot_idle_takes_it_as_a_second_eval_worker(tmp_path):
    """a -> e1, a -> e2, e1 -> f: after a, two evaluations share the two slots; the one left alone takes both."""
    def job(kind, name, needs=()):
        return Job(kind, name, [name], done=tmp_path / f"{name}.done", needs=needs)

    seen = {}
    fake = launcher(tmp_path)

    def launch(j, logfile):
        seen[j.name] = (list(j.argv), j.slots)
        return fake(j, logfile)

    jobs = [job("train", "a"), job("eval", "e1", ("a",)), job("eval", "e2", ("a",)), job("train", "f", ("e1",))]
    run_jobs(jobs, tmp_path, workers=2, launch=launch, log=lambda *a: None)
    assert seen["e1"] == (["e1"], 1) and seen["e2"] == (["e2"], 1)  # side by side: one worker each
    for name in ("a", "e1", "e2", "f"):
        (tmp_path / f"{name}.done").unlink()
    jobs = [job("train", "a"), job("eval", "e1", ("a",))]
    run_jobs(jobs, tmp_path, workers=2, launch=launch, log=lambda *a: None)
    assert seen["e1"] == (["e1", "--workers", "2"], 2)  # alone: both slots


def test_a_ray_address_without_the_ray_backend_is_refused(tmp_path, capsys):
    from phaforce_bench.app.cli import main

    assert main(["run", "--profile", "quick", "--address", "auto", "--out", str(tmp_path), "--dry-run"]) == 2
    assert "--address auto: a Ray cluster's address, for --backend ray only" in capsys.readouterr().err


def test_a_failed_job_skips_what_needs_it_and_the_rest_goes_on(tmp_path):
    timing = run_jobs(fake_jobs(tmp_path), tmp_path, workers=1, launch=launcher(tmp_path, fail=("b",)),
                      log=lambda *a: None)
    assert sorted(order(tmp_path)) == ["a", "b", "c"]
    assert timing["failed"]["b"].startswith("exit status 1; see") and "which failed" in timing["failed"]["d"]
    assert not (tmp_path / "b.done").exists() and (tmp_path / "c.done").exists()


def test_a_killed_run_continues_where_it_stopped(tmp_path):
    jobs = fake_jobs(tmp_path)
    records = []
    with pytest.raises(KeyboardInterrupt):
        run_jobs(jobs, tmp_path, workers=1, launch=launcher(tmp_path, stop_at="c"), log=lambda *a: None,
                 on_change=records.append)
    first = order(tmp_path)
    assert "c" not in first and "a" in first
    assert records[-1]["finished"] == sorted(first) and records[-1]["wall_s"] > 0  # run.json gets the interruption
    timing = run_jobs(jobs, tmp_path, workers=1, launch=launcher(tmp_path), log=lambda *a: None)
    assert sorted(order(tmp_path)) == ["a", "b", "c", "d"]  # each job ran once over the two sessions
    assert set(timing["skipped"]) == set(first)


def test_a_job_running_when_the_run_is_stopped_keeps_its_time_so_far(tmp_path):
    """Its part counts toward its duration once a later session finishes it (report.recorded_durations)."""
    records = []
    with pytest.raises(KeyboardInterrupt):  # two slots: b starts, then the runner is killed as c would start
        run_jobs(fake_jobs(tmp_path), tmp_path, workers=2, launch=launcher(tmp_path, stop_at="c"),
                 log=lambda *a: None, on_change=records.append)
    assert list(records[-1]["interrupted"]) == ["b"] and records[-1]["interrupted"]["b"] >= 0.0
    assert "b" not in records[-1]["durations"]


HERE = "AMD EPYC (family 26, model 2, stepping 1), 2 cores, 24 GiB, Linux 7.3.0, MUJOCO_GL=egl, torch 2.13.0+cpu"


def test_the_eta_comes_from_the_durations_of_the_same_kind_and_method_on_this_machine(tmp_path):
    from phaforce_bench.app.runner.report import recorded_durations
    from phaforce_bench.app.runner.scheduler import FIRST_GUESS_S, Progress
    from phaforce_bench.lib.machine import machine_description

    def job(kind, method, task):
        return Job(kind, f"{kind} {method} on {task}", [], done=tmp_path / task, method=method, task=task)
    jobs = [job("train", "dp", "usb"), job("train", "phaforce", "usb"), job("train", "phaforce", "drawer"),
            job("eval", "dp", "usb")]
    (tmp_path / "run.json").write_text(json.dumps({"sessions": [  # an earlier session of the run, as run.json has it
        {"job_wall_s": {"train dp on usb": 1000.0, "train phaforce on usb": 2000.0, "eval dp on usb": 9.0},
         "failed": {"eval dp on usb": "exit status 1"}, "machine": machine_description()}]}))
    history = recorded_durations(tmp_path)
    assert history == {"train dp on usb": 1000.0, "train phaforce on usb": 2000.0}  # a failed job's time is not one
    progress = Progress(jobs, workers=2, log=lambda *a: None, history=history)
    assert progress.estimate(jobs[2]) == 2000.0  # PhaForce on another task: PhaForce's time, not DP's
    # not timed yet: the nearest timed base class's (w/o PB is a PhaForce, RDP a DP), else any training's mean
    assert progress.estimate(job("train", "phaforce_wo_pb", "usb")) == 2000.0
    assert progress.estimate(job("train", "rdp", "usb")) == 1000.0
    assert progress.estimate(job("train", "toy", "usb")) == 1500.0
    assert progress.estimate(jobs[3]) == FIRST_GUESS_S["eval"]  # nothing of the kind timed
    assert progress.eta([jobs[2], jobs[3]], [], now=0.0) == 2000.0  # side by side: the longer one's end
    assert recorded_durations(tmp_path / "none") == {}
    # a training stopped with its session and resumed by the next counts both parts; one still unfinished, none
    (tmp_path / "run.json").write_text(json.dumps({"sessions": [
        {"job_wall_s": {}, "job_interrupted_s": {"train dp on usb": 700.0, "train rdp on usb": 50.0},
         "machine": machine_description()},
        {"job_wall_s": {"train dp on usb": 300.0}, "machine": machine_description()}]}))
    assert recorded_durations(tmp_path) == {"train dp on usb": 1000.0}
    # a finished training's own logs carry its time over every session (a resume before job_interrupted_s existed,
    # or a run of the job's command outside the runner): the larger of the two counts
    run = tmp_path / "runs" / "phaforce_usb"
    run.mkdir(parents=True)
    (run / "done").touch()
    for stage, elapsed in (("cap", 100.0), ("slow", 2500.0)):
        (run / f"log_{stage}.csv").write_text(f"step,loss,elapsed_s\n25,1.0,10.0\n1500,0.1,{elapsed}\n")
    trained = Job("train", "train phaforce on usb", [], done=run / "done", method="phaforce", task="usb")
    assert recorded_durations(tmp_path, [trained]) == {"train dp on usb": 1000.0, "train phaforce on usb": 2600.0}


def test_the_eta_scales_with_a_jobs_size_trainings_steps_and_evaluations_horizon(tmp_path):
    """The cpu profile trains wiping for 12000 steps and the plug-in tasks for 6000; wiping's horizon is 1008 steps,
    charger's 720: the same machine's seconds per sample and per episode step carry over between them."""
    from phaforce_bench.app.runner.plan import plan_jobs
    from phaforce_bench.app.runner.scheduler import FIRST_GUESS_S, Progress
    from phaforce_bench.core.registry import get_task

    jobs = {j.name: j for j in plan_jobs(resolve_profile("cpu", tasks=["charger", "wipe-id"], methods=["dp"]),
                                         tmp_path)}
    charger, wipe = jobs["train dp on charger"], jobs["train dp on wipe-id"]
    assert wipe.work == 2 * charger.work == 2 * 6000 * 64
    progress = Progress(list(jobs.values()), workers=2, log=lambda *a: None,
                        history={"train dp on charger": 1200.0, "eval dp on charger": 100.0})
    assert progress.estimate(wipe) == 2400.0
    ratio = get_task("wipe-id").horizon / get_task("charger").horizon
    assert progress.estimate(jobs["eval dp on wipe-id"]) == pytest.approx(100.0 * ratio)
    # a run narrowed to wiping reads the folder's charger durations through the whole profile's jobs (`known`)
    narrowed = [j for j in jobs.values() if j.task.startswith("wipe")]
    alone = Progress(narrowed, workers=2, log=lambda *a: None, history={"train dp on charger": 1200.0})
    assert alone.estimate(wipe) == FIRST_GUESS_S["train"]  # the charger job is not in the plan: no rate
    known = Progress(narrowed, workers=2, log=lambda *a: None, history={"train dp on charger": 1200.0},
                     known=list(jobs.values()))
    assert known.estimate(wipe) == 2400.0


def test_video_jobs_render_the_first_trial_of_every_evaluation_with_its_policy(tmp_path):
    from phaforce_bench.app.runner.plan import video_jobs

    profile = resolve_profile("cpu")
    jobs = {j.name: j for j in video_jobs(profile, tmp_path)}
    assert set(jobs) == {f"video {m} on {t}" for m, t in evaluations(profile)}
    job = jobs["video phaforce on wipe-ood"]
    argv = job.argv
    assert job.needs == ("train phaforce on wipe-id",) and argv[argv.index("--trials") + 1] == "1"
    assert argv[argv.index("--seed") + 1] == str(profile.eval_seed)  # the first trial of the evaluation
    assert argv[argv.index("--video") + 1] == str(tmp_path / "videos" / "phaforce_wipe-ood.mp4")
    assert argv[argv.index("--checkpoint") + 1] == str(tmp_path / "runs" / "phaforce_wipe-id" / "policy.pt")
    assert jobs["video phaforce_wo_fast on usb"].needs == ("derive phaforce_wo_fast on usb",)


def test_a_dry_run_says_what_is_done_and_what_would_run_and_runs_nothing(tmp_path):
    from phaforce_bench.app.runner.scheduler import plan_text

    jobs = fake_jobs(tmp_path)  # a -> b -> d and a -> c
    (tmp_path / "a.done").touch()
    (tmp_path / "d.done").touch()  # done, but b, which it needs, would run: d runs again (make's rule)
    text = plan_text(jobs, history={"a": 600.0}, workers=1)
    lines = text.splitlines()
    assert lines[0] == "done    a" and lines[1].startswith("to run  b  (~0:10:00)")  # a's time: the same kind
    assert lines[3].startswith("to run  d") and lines[-1] == "1 of 4 jobs done, 3 to run: ETA 0:30:00 at 1 at a time"
    assert not (tmp_path / "order.txt").exists() and not (tmp_path / "logs").exists()


def test_run_dry_run_prints_the_plan_of_the_profile_and_writes_nothing(tmp_path, capsys):
    from phaforce_bench.app.cli import main

    out = tmp_path / "quick"
    # 8 jobs, 9 of the profile's sweep evaluations and 3 videos, estimated by the calibration (no records here)
    assert main(["run", "--profile", "quick", "--out", str(out), "--dry-run", "--video"]) == 0
    printed = capsys.readouterr().out
    assert "to run  collect charger" in printed and "to run  video phaforce_wo_fast on charger" in printed
    assert "to run  eval dp on charger at socket_offset=0.003" in printed and "calibrating: 20 jobs" in printed
    assert printed.strip().splitlines()[-1].startswith("0 of 20 jobs done, 20 to run: ETA") and not out.exists()


def test_a_plan_needing_an_unknown_job_is_refused(tmp_path):
    with pytest.raises(ValueError, match="needs \\['x'\\]"):
        run_jobs([Job("eval", "e", ["e"], done=Path(tmp_path / "e"), needs=("x",))], tmp_path)


def test_a_sweep_evaluates_the_runs_policies_across_the_parameter_on_the_tasks_that_take_it(tmp_path):
    from phaforce_bench.app.runner.plan import parse_sweep, sweep_jobs

    profile = resolve_profile("cpu", methods=["dp", "phaforce_wo_fast"])
    assert parse_sweep("board_raise=0,0.01,0.02") == ("board_raise", (0.0, 0.01, 0.02))
    jobs = sweep_jobs(profile, tmp_path, *parse_sweep("board_raise=0,0.01,0.03"))
    assert {j.task for j in jobs} == {"wipe-id"}  # Wipe-OOD is Wipe-ID's shifted copy: the curve passes through it
    # 0 is Wipe-ID's own evaluation and 0.03 Wipe-OOD's (the same environment): no job evaluates them again
    assert all("board_raise=0.01" in j.name for j in jobs)
    job = next(j for j in jobs if j.method == "phaforce_wo_fast")
    assert job.needs == ("derive phaforce_wo_fast on wipe-id",) and job.argv[-2:] == ["--env", "board_raise=0.01"]
    assert str(job.done).endswith("sweeps/board_raise=0.01/eval_phaforce_wo_fast_wipe-id.summary.json")
    # every training seed of a cell is swept, as the main table evaluates it (the cpu profile: 3 of PhaForce)
    seed2 = next(j for j in jobs if j.method == "phaforce_wo_fast" and j.name.endswith("board_raise=0.01 seed 2"))
    assert seed2.needs == ("derive phaforce_wo_fast on wipe-id seed 2",)
    assert str(seed2.done).endswith("sweeps/board_raise=0.01/eval_phaforce_wo_fast_wipe-id_seed2.summary.json")
    assert "runs/phaforce_wo_fast_wipe-id_seed2/policy.pt" in " ".join(seed2.argv)
    cells = sum(profile.seeds_of(m) for m, _ in evaluations(profile))
    # 3 is the evaluation's own planner latency (eval --latency's default, ExecutorConfig's): read from eval/, not run
    latency = sweep_jobs(profile, tmp_path, *parse_sweep("latency_steps=0,3,6"))
    assert sorted({tuple(j.argv[-2:]) for j in latency}) == [("--latency", "0"), ("--latency", "6")]
    assert len(latency) == 2 * cells
    protocol = sweep_jobs(profile, tmp_path, *parse_sweep("early_stop=1,0"))  # the same policies to the horizon
    end_state = next(j for j in protocol if j.name == "eval dp on charger at early_stop=0")
    assert len(protocol) == cells and end_state.argv[-1] == "--no-early-stop"
    assert str(end_state.done).endswith("sweeps/early_stop=0/eval_dp_charger.summary.json")
    for bad in ("board_raise", "board_raise=a,b", "=1"):
        with pytest.raises(ValueError, match="expected PARAM=V1,V2"):
            parse_sweep(bad)
    with pytest.raises(ValueError, match="no task of the run takes it"):
        sweep_jobs(profile, tmp_path, "friction", (1.0,))


def test_sweep_values_are_finite_distinct_and_whole_steps_for_executor_settings():
    from phaforce_bench.app.runner.plan import parse_sweep

    for bad, why in (("horizon=40,40", "given twice"), ("board_raise=0,0.0", "given twice"),
                     ("board_raise=nan,inf", "finite"), ("latency_steps=1.5", "whole numbers"),
                     ("latency_steps=-3", "whole numbers"), ("early_stop=0,2", "<= 1")):
        with pytest.raises(ValueError, match=why):
            parse_sweep(bad)
    assert parse_sweep("latency_steps=0,3.0") == ("latency_steps", (0, 3))


@pytest.mark.parametrize("sweep, words", [("board_raise=0,0.5", ["--sweep on wipe-id", "board_raise=0.5", "[0, 0.1]"]),
                                          ("socket_offset=-0.03,0", ["--sweep on charger", "socket_offset=-0.03"]),
                                          ("perception_noise=0,1", ["--sweep perception_noise", "2 floats"])])
def test_sweep_values_outside_the_parameters_declared_range_are_refused_when_planned(tmp_path, capsys, sweep, words):
    from phaforce_bench.app.cli import main

    assert main(["run", "--profile", "cpu", "--tasks", "charger", "wipe-id", "--sweep", sweep, "--dry-run",
                 "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert not (tmp_path / "r").exists()


def test_a_plan_with_two_jobs_of_one_name_is_refused_before_any_runs(tmp_path):
    jobs = [Job("eval", "e", ["e"], done=Path(tmp_path / "e1")), Job("eval", "e", ["e"], done=Path(tmp_path / "e2"))]
    with pytest.raises(ValueError, match="two jobs named \\['e'\\]"):
        run_jobs(jobs, tmp_path, launch=lambda job, log: pytest.fail("a job was started"))


def test_a_run_that_would_evaluate_nothing_says_so_and_fails(tmp_path, capsys):
    from phaforce_bench.app.cli import main

    assert main(["run", "--methods", "phaforce_wo_fast", "--tasks", "drawer", "--out", str(tmp_path / "r")]) == 2
    assert "no evaluation" in capsys.readouterr().err and not (tmp_path / "r").exists()


def test_a_derive_job_builds_the_variant_from_the_finished_run_as_the_runner_launches_it(tmp_path, smoke_run):
    """The plan's derive job (PhaForce w/o Fast from PhaForce's run), through the runner's own launcher: the variant
    is PhaForce's networks without the corrector. The whole pipeline, killed and rerun, is in test_runner_faults."""
    import torch

    from phaforce_bench.app.runner.scheduler import launch
    from phaforce_bench.core.policy import load_policy

    run, _ = smoke_run("phaforce", "usb")
    out = tmp_path / "study"
    shutil.copytree(run, out / "runs" / "phaforce_usb")
    (out / "runs" / "phaforce_usb" / "done").touch()
    profile = resolve_profile("quick", tasks=["usb"], methods=["phaforce_wo_fast"])
    jobs = [j for j in plan_jobs(profile, out) if j.kind != "eval"]
    assert [j.kind for j in jobs] == ["collect", "train", "derive"]
    jobs[0].done.parent.mkdir(parents=True)
    jobs[0].done.touch()  # its dataset made the smoke run
    timing = run_jobs(jobs, out, 1, log=lambda *a: None, launch=launch)
    assert timing["finished"] == ["derive phaforce_wo_fast on usb"] and jobs[2].done.exists()
    derived, meta = load_policy(out / "runs" / "phaforce_wo_fast_usb" / "policy.pt", method="phaforce_wo_fast")
    full, _ = load_policy(run / "policy.pt")
    assert meta["derived_from"].endswith("phaforce_usb/policy.pt")
    shared = {k: v for k, v in full.state_dict().items() if k in derived.state_dict()}
    assert shared and all(torch.equal(v, derived.state_dict()[k]) for k, v in shared.items())


def test_a_killed_run_keeps_the_record_of_the_jobs_it_finished(tmp_path):
    from phaforce_bench.app.runner.report import update_run_record

    profile, seen = resolve_profile("quick"), []

    def record(timing):
        seen.append(list(timing["finished"]))
        update_run_record(tmp_path, profile, "phaforce-bench run", timing, session="s1")

    with pytest.raises(KeyboardInterrupt):
        run_jobs(fake_jobs(tmp_path), tmp_path, workers=1, launch=launcher(tmp_path, stop_at="c"), log=lambda *a: None,
                 on_change=record)
    assert seen[-1] == ["a", "b"]  # recorded as each job ended: the kill does not lose them
    rec = json.loads((tmp_path / "run.json").read_text())
    assert len(rec["sessions"]) == 1 and rec["sessions"][0]["jobs_run"] == 2  # one entry per session, replaced
    update_run_record(tmp_path, profile, "phaforce-bench run", {"finished": ["c", "d"], "skipped": ["a", "b"],
                                                                 "failed": {}, "durations": {}, "wall_s": 5.0}, "s2")
    rec = json.loads((tmp_path / "run.json").read_text())
    assert [s["session"] for s in rec["sessions"]] == ["s1", "s2"]
    assert rec["total_wall_s"] == pytest.approx(sum(s["wall_s"] for s in rec["sessions"]))


def test_a_results_folder_of_another_profile_or_version_is_refused(tmp_path):
    from phaforce_bench.core.executor import EXECUTOR_VERSION
    from phaforce_bench.app.runner.folder import check_results_folder
    from phaforce_bench.app.runner.report import update_run_record

    quick, cpu = resolve_profile("quick"), resolve_profile("cpu")
    check_results_folder(tmp_path, quick)  # an empty folder is fine
    update_run_record(tmp_path, quick, "phaforce-bench run --profile quick",
                      {"finished": [], "skipped": [], "failed": {}, "durations": {}, "wall_s": 0.0})
    check_results_folder(tmp_path, resolve_profile("quick", methods=["dp"], workers=1))  # narrowing: the same study
    with pytest.raises(ValueError, match="policy_profile = 'quick'.*another --out"):
        check_results_folder(tmp_path, cpu)
    (tmp_path / "eval").mkdir()
    from phaforce_bench.core.registry import get_task
    for method in ("dp", "phaforce"):
        summary = tmp_path / "eval" / f"eval_{method}_wipe-id.summary.json"
        summary.write_text(json.dumps({"run": {"method": method, "task": "wipe-id", "task_version":
                                               get_task("wipe-id").version, "executor_version": EXECUTOR_VERSION - 1},
                                       "results": {"trials": 1, "successes": 0}}))  # valid but for its version
        if method == "dp":  # version 3 changed only what a residual corrector sees: DP's trials carry over
            check_results_folder(tmp_path, quick)
    with pytest.raises(ValueError, match=f"eval_phaforce_wipe-id.summary.json: evaluated with executor_version "
                                         f"{EXECUTOR_VERSION - 1}, this code has {EXECUTOR_VERSION}"):
        check_results_folder(tmp_path, quick)
    from phaforce_bench.app.cli import main
    assert main(["run", "--profile", "quick", "--out", str(tmp_path)]) == 2  # refused before any job starts


def test_a_collection_takes_every_slot_and_runs_before_the_trainings(tmp_path):
    profile = resolve_profile("cpu", workers=2)
    jobs = plan_jobs(profile, tmp_path)
    kinds = [j.kind for j in jobs]
    assert kinds[:4] == ["collect"] * 4 and "collect" not in kinds[4:]
    collect = jobs[0]
    assert collect.slots == 2 and collect.argv[collect.argv.index("--workers") + 1] == "2"
    started = []

    def launch(job, logfile):
        started.append(job.name)
        return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.05)"])

    two = [Job("collect", "c", ["c"], done=tmp_path / "c.done", slots=2),
           Job("train", "t1", ["t"], done=tmp_path / "t1.done", needs=("c",)),
           Job("train", "t2", ["t"], done=tmp_path / "t2.done")]
    timing = run_jobs(two, tmp_path, workers=2, launch=launch, log=lambda *a: None)
    assert sorted(timing["finished"]) == ["c", "t1", "t2"]
    assert started == ["c", "t1", "t2"]  # t2, ready from the start, waited for the two slots c held


def test_a_job_whose_prerequisite_runs_again_runs_again(tmp_path):
    """A fresh clone holds committed evaluations but no trained policies: retraining must re-evaluate, not keep
    the committed numbers."""
    jobs = fake_jobs(tmp_path)
    for name in ("c", "d"):  # outputs committed, their prerequisites' not
        (tmp_path / f"{name}.done").touch()
    timing = run_jobs(jobs, tmp_path, workers=1, launch=launcher(tmp_path), log=lambda *a: None)
    assert sorted(order(tmp_path)) == ["a", "b", "c", "d"] and timing["skipped"] == []


def test_keeping_evaluations_runs_only_what_the_missing_ones_need(tmp_path):
    """A study continued in a session that kept the records but not the checkpoints (--keep-evaluations): the
    committed evaluations stand, and only the jobs a missing one needs run. a -> b -> d and a -> c, as in
    fake_jobs, with the leaves c and d the evaluations."""
    from phaforce_bench.app.runner.scheduler import up_to_date

    jobs = fake_jobs(tmp_path)
    (tmp_path / "c.done").touch()  # c evaluated and committed; d not
    assert up_to_date(jobs, keep_evaluations=True) == {"c"}
    timing = run_jobs(jobs, tmp_path, workers=1, launch=launcher(tmp_path), log=lambda *a: None,
                      keep_evaluations=True)
    assert order(tmp_path) == ["a", "b", "d"] and timing["skipped"] == ["c"]
    assert up_to_date(jobs, keep_evaluations=True) == {"a", "b", "c", "d"}
    for name in "ab":  # a fresh clone again: every evaluation recorded, nothing runs
        (tmp_path / f"{name}.done").unlink()
    assert up_to_date(jobs, keep_evaluations=True) == {"a", "b", "c", "d"} and up_to_date(jobs) == set()


def test_a_sweep_point_that_is_one_of_the_runs_own_evaluations_is_planned_once_and_tabulated_from_it(tmp_path):
    from phaforce_bench.app.runner.plan import sweep_aliases, sweep_point_source
    from phaforce_bench.app.runner.report import record_sweep_aliases, sweep_tables

    profile = resolve_profile("cpu", tasks=["wipe-id", "wipe-ood"], methods=["dp"])
    assert sweep_point_source(profile, "wipe-id", "board_raise", 0.0) == "wipe-id"
    assert sweep_point_source(profile, "wipe-id", "board_raise", 0.03) == "wipe-ood"
    assert sweep_point_source(profile, "wipe-id", "board_raise", 0.02) is None
    assert sweep_point_source(resolve_profile("cpu", tasks=["wipe-id"]), "wipe-id", "board_raise", 0.03) is None
    assert sweep_point_source(profile, "wipe-id", "early_stop", 1) == "wipe-id"
    aliases = sweep_aliases(profile, "board_raise", (0.0, 0.02, 0.03))
    assert aliases == {0.0: {"wipe-id": ("wipe-id", ["dp"])}, 0.03: {"wipe-id": ("wipe-ood", ["dp"])}}

    def record(path, task, successes, seed=None):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"run": {"method": "dp", "profile": "cpu", "task": task, "checkpoint_sha256": "a",
                                            **({"train_seed": seed} if seed is not None else {})},
                                    "results": {"task": task, "trials": 20, "successes": successes, "metrics": {}}}))

    record(tmp_path / "eval" / "eval_dp_wipe-id.summary.json", "wipe-id", 16)
    record(tmp_path / "eval" / "eval_dp_wipe-ood.summary.json", "wipe-ood", 2)
    record(tmp_path / "eval" / "eval_dp_force_wipe-ood.summary.json", "wipe-ood", 9)  # not swept: not read
    record(tmp_path / "sweeps" / "board_raise=0.02" / "eval_dp_wipe-id.summary.json", "wipe-id", 5)
    record_sweep_aliases(tmp_path, "board_raise", aliases)
    (param, table), = sweep_tables(tmp_path, profile)
    assert table.header == ["Method", "board_raise=0", "board_raise=0.02", "board_raise=0.03"]
    assert [v["method"] for v in table.values] == ["dp"]  # DP force-concat's Wipe-OOD record is no sweep point
    assert [table.values[0][f"sr@{v}"] for v in ("0", "0.02", "0.03")] == pytest.approx([80, 25, 10])  # percent
    assert "At board_raise=0.03 the cells are the Wipe-OOD evaluations (the same environment" in table.caption


def test_a_sweep_of_policies_since_retrained_is_left_out_of_the_report(tmp_path):
    from phaforce_bench.app.runner.report import sweep_tables

    def record(path, sha, successes):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"run": {"method": "dp", "profile": "quick", "task": "charger",
                                            "checkpoint_sha256": sha},
                                    "results": {"task": "charger", "trials": 20, "successes": successes,
                                                "metrics": {}}}))

    record(tmp_path / "eval" / "eval_dp_charger.summary.json", "new", 8)
    record(tmp_path / "sweeps" / "socket_offset=0.003" / "eval_dp_charger.summary.json", "new", 6)
    record(tmp_path / "sweeps" / "socket_offset=0.006" / "eval_dp_charger.summary.json", "old", 3)
    (param, table), = sweep_tables(tmp_path, resolve_profile("quick"))
    assert param == "socket_offset" and table.header == ["Method", "socket_offset=0.003"]  # the old policy's point out


def test_the_report_copies_the_configs_of_finished_trainings_only(tmp_path):
    from phaforce_bench.app.runner.report import copy_configs

    for run, finished in (("dp_usb", True), ("phaforce_usb_seed1", False)):
        (tmp_path / "runs" / run).mkdir(parents=True)
        (tmp_path / "runs" / run / "config.json").write_text(f'{{"run": "{run}"}}')
        if finished:
            (tmp_path / "runs" / run / "done").touch()
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "phaforce_usb_seed1.json").write_text("{}")  # copied while it was thought finished
    copy_configs(tmp_path)
    assert sorted(p.name for p in (tmp_path / "configs").iterdir()) == ["dp_usb.json"]
    assert (tmp_path / "configs" / "dp_usb.json").read_text() == '{"run": "dp_usb"}'


def test_a_trainings_evaluations_and_sweeps_run_before_the_next_training(tmp_path):
    """The runner evaluates a policy as soon as it is trained (evaluations_first), so a study stopped part way
    holds whole cells: their records stand on a machine without the checkpoints (--keep-evaluations)."""
    from phaforce_bench.app.runner.plan import evaluations_first, parse_sweep, sweep_jobs

    profile = resolve_profile("cpu", tasks=["wipe-id", "wipe-ood"], methods=["dp", "phaforce", "phaforce_wo_fast"])
    planned = plan_jobs(profile, tmp_path) + sweep_jobs(profile, tmp_path, *parse_sweep("board_raise=0,0.01,0.02"))
    jobs = evaluations_first(planned)
    assert sorted(j.name for j in jobs) == sorted(j.name for j in planned)
    position = {j.name: i for i, j in enumerate(jobs)}
    assert all(position[n] < position[j.name] for j in jobs for n in j.needs)  # still in dependency order
    trains = [position[j.name] for j in jobs if j.kind == "train"]
    for j in jobs:  # everything that waits on a policy comes before the next training starts
        if j.kind not in ("train", "collect"):
            ready = max(position[n] for n in j.needs)
            assert all(position[j.name] < t for t in trains if t > ready), j.name
    assert [j.kind for j in jobs[:3]] == ["collect", "train", "eval"]
    # one slot, the plan order train t1, train t2, eval e1, eval e2: the evaluation of t1 runs before t2 trains
    raw = [Job("train", "t1", ["t1"], done=tmp_path / "t1.done"), Job("train", "t2", ["t2"], done=tmp_path / "t2.done"),
           Job("eval", "e1", ["e1"], done=tmp_path / "e1.done", needs=("t1",)),
           Job("eval", "e2", ["e2"], done=tmp_path / "e2.done", needs=("t2",))]
    started = []

    def launch(job, logfile):
        started.append(job.name)
        return subprocess.Popen([sys.executable, "-c", "pass"])

    run_jobs(evaluations_first(raw), tmp_path, workers=1, launch=launch, log=lambda *a: None)
    assert started == ["t1", "e1", "t2", "e2"]
    with pytest.raises(ValueError, match="cycle"):
        evaluations_first([Job("eval", "x", ["x"], done=tmp_path / "x", needs=("y",)),
                           Job("eval", "y", ["y"], done=tmp_path / "y", needs=("x",))])


def test_only_sessions_of_this_machine_give_rates_and_a_description_without_the_cpu_family_is_none():
    from phaforce_bench.app.runner.rates import cpu_identity, same_machine

    assert cpu_identity(HERE) == ("AMD EPYC (family 26, model 2, stepping 1)", 2)
    assert same_machine(HERE.replace("torch 2.13.0+cpu", "torch 2.14.0+cpu"), HERE)  # the CPU and its cores
    assert not same_machine(HERE.replace("family 26", "family 25"), HERE)  # another generation of one name
    assert not same_machine(HERE.replace("2 cores", "4 cores"), HERE)
    # written before descriptions named the family: "AMD EPYC" covers two generations on this VM
    assert not same_machine("AMD EPYC, 2 cores, 24 GiB, Linux 7.3.0, MUJOCO_GL=egl", HERE)
    assert not same_machine(None, HERE) and not same_machine(HERE, "AMD EPYC, 2 cores")


def test_a_folders_sessions_of_other_machines_are_left_out_of_the_history(tmp_path):
    from phaforce_bench.app.runner.report import recorded_durations

    (tmp_path / "run.json").write_text(json.dumps({"sessions": [
        {"job_wall_s": {"train dp on usb": 1000.0}, "machine": HERE},
        {"job_wall_s": {"train phaforce on usb": 5000.0}, "machine": HERE.replace("family 26", "family 25")},
        {"job_wall_s": {"eval dp on usb": 70.0}, "machine": "AMD EPYC, 2 cores, 24 GiB, Linux 7.3.0"},
        {"job_wall_s": {"collect usb": 20.0}},
        {"job_wall_s": {"train dp on usb": 7.0}, "machine": HERE}]}))  # a later session found it done
    assert recorded_durations(tmp_path, machine=HERE) == {"train dp on usb": 1000.0}


def test_the_calibration_estimates_a_job_this_machine_has_not_timed_and_a_timed_rate_comes_first(tmp_path):
    from phaforce_bench.app.runner.scheduler import FIRST_GUESS_S, Progress

    def job(kind, method, task, work=1.0):
        return Job(kind, f"{kind} {method} on {task}", [], done=tmp_path / task, method=method, task=task, work=work)
    dp, phaforce, rdp, wo_pb = (job("train", "dp", "usb", 10.0), job("train", "phaforce", "usb", 10.0),
                                job("train", "rdp", "usb"), job("train", "phaforce_wo_pb", "usb"))
    calibrated = {dp.name: 300.0, phaforce.name: 700.0, rdp.name: 450.0}
    progress = Progress([dp, phaforce, rdp, wo_pb], workers=2, log=lambda *a: None,
                        history={dp.name: 1000.0}, calibrated=calibrated)
    assert progress.estimate(dp) == 1000.0  # this machine's own time of the job beats the calibration's
    assert progress.estimate(phaforce) == 700.0 and progress.estimate(rdp) == 450.0  # not DP's rate: untimed
    assert progress.estimate(wo_pb) == 100.0  # neither: the nearest timed base class's (DP's) rate, per unit
    assert Progress([job("eval", "dp", "usb")], 2, None).estimate(job("eval", "dp", "usb")) == FIRST_GUESS_S["eval"]


def test_the_calibration_times_each_part_once_and_scales_it_by_each_jobs_size(tmp_path, monkeypatch):
    """No real job runs: the timings are replaced; the estimates follow the job's size and the JOB_FACTORS."""
    from phaforce_bench.app.runner import rates
    from phaforce_bench.core.registry import get_task

    calls = []
    monkeypatch.setattr(rates, "_rollout", lambda task: (calls.append(("env", task)) or (0.002, [{}])))
    monkeypatch.setattr(rates, "_synthetic_dataset", lambda path, task, frames, samples: path)
    monkeypatch.setattr(rates, "_training_rates", lambda method, data, profile: calls.append(("train", method))
                        or {"main": 0.1})
    monkeypatch.setattr(rates, "_eval_step_seconds", lambda method, profile: calls.append(("eval", method)) or 0.003)
    jobs = plan_jobs(resolve_profile("cpu", tasks=["charger", "wipe-id"], methods=["dp"]), tmp_path)
    estimates = rates.calibrate(jobs, "cpu", log=lambda *a: None)
    assert set(estimates) == {j.name for j in jobs}
    # each part timed once for the whole plan (a method's planning and corrector calls twice, the faster kept)
    assert sorted(set(calls)) == [("env", "charger"), ("env", "wipe-id"), ("eval", "dp"), ("train", "dp")]
    assert calls.count(("train", "dp")) == calls.count(("env", "charger")) == 1 and calls.count(("eval", "dp")) == 2
    factor, start = rates.JOB_FACTORS["train"]
    assert estimates["train dp on charger"] == pytest.approx(start + factor * 6000 * 0.1)
    assert estimates["train dp on wipe-id"] == pytest.approx(start + factor * 12000 * 0.1)  # the cpu wiping recipe
    assert estimates["train dp on charger seed 1"] == estimates["train dp on charger"]
    factor, start = rates.JOB_FACTORS["eval"]
    horizon = get_task("wipe-id").horizon
    assert estimates["eval dp on wipe-id"] == pytest.approx(start + factor * 20 * horizon * (0.002 + 0.003))
    factor, start = rates.JOB_FACTORS["collect"]
    assert estimates["collect charger"] == pytest.approx(start + factor * 80 * get_task("charger").horizon * 0.002 / 2)
    assert rates.calibrate(jobs, "paper", obs_mode="image") == {}  # image observations: left to the first guesses


def test_a_failed_calibration_leaves_the_job_to_its_first_guess(tmp_path, monkeypatch):
    from phaforce_bench.app.runner import rates

    def broken(task):
        raise RuntimeError("no GL")
    monkeypatch.setattr(rates, "_rollout", broken)
    said = []
    jobs = plan_jobs(resolve_profile("quick"), tmp_path)
    assert rates.calibrate(jobs, "quick", log=said.append) == {"derive phaforce_wo_fast on charger": rates.DERIVE_S}
    assert any("collect charger not timed (RuntimeError: no GL)" in line for line in said)


def test_the_calibration_times_a_real_network_and_environment_in_seconds(tmp_path):
    """The real timings on the smoke profile's network: every job of a small plan gets a positive estimate."""
    from phaforce_bench.app.runner import rates

    profile = RUN_PROFILES["quick"].__class__("toy", "smoke", tasks=("usb",), methods=("dp",), ablations={},
                                              demos=2, trials=2, workers=1)
    jobs = plan_jobs(profile, tmp_path)
    said = []
    estimates = rates.calibrate(jobs, "smoke", log=said.append)
    assert set(estimates) == {j.name for j in jobs} and all(e > 0 for e in estimates.values()), said


def test_the_eta_is_the_end_of_the_schedule_the_scheduler_would_run():
    """The committed quick run's per-job times (results/quick/run.json, first session: its 8 jobs in 512 s on 2
    workers) give its schedule: collect, the two trainings side by side, each one's evaluations after it."""
    from phaforce_bench.app.runner.scheduler import Progress, schedule_end

    root = Path(__file__).resolve().parents[1] / "results" / "quick"
    record = json.loads((root / "run.json").read_text())
    durations = record["sessions"][0]["job_wall_s"]
    jobs = evaluations_first(plan_jobs(resolve_profile("quick"), root))
    assert set(durations) == {j.name for j in jobs}
    end = schedule_end([], {}, jobs, lambda j: durations[j.name], 2)
    assert end == pytest.approx(record["sessions"][0]["wall_s"], rel=0.05)
    assert end > sum(durations.values()) / 2 + 60  # not the sum over the workers: the PhaForce training waits
    # one worker: one job after another; a job still running counts what it has left
    assert schedule_end([], {}, jobs, lambda j: durations[j.name], 1) == pytest.approx(sum(durations.values()))
    progress = Progress(jobs, 2, None, history=durations)
    train = next(j for j in jobs if j.name == "train phaforce on charger")
    rest = [j for j in jobs if j.name not in ("collect charger", "train dp on charger", train.name)]
    assert progress.eta(rest, [(train, 0.0)], now=400.0) == pytest.approx(21.3 + 46.0 + 4.5 + 54.0, abs=15)


def test_the_quick_profile_sweeps_what_its_committed_folder_holds_unless_told_not_to(tmp_path, capsys):
    from phaforce_bench.app.cli import main
    from phaforce_bench.app.runner.plan import run_sweeps

    quick = resolve_profile("quick")
    root = Path(__file__).resolve().parents[1] / "results" / "quick"
    committed = sorted(p.name.partition("=")[0] for p in (root / "sweeps").iterdir())
    assert sorted({p for p, _ in run_sweeps(quick)}) == sorted(set(committed))  # the main command makes them
    assert run_sweeps(quick, profile_sweeps=False) == []
    assert dict(run_sweeps(quick, ["socket_offset=0,0.002"]))["socket_offset"] == (0.0, 0.002)  # replaced
    assert run_sweeps(resolve_profile("quick", tasks=["wipe-id"])) == [("early_stop", (1, 0))]  # no socket there
    assert main(["run", "--profile", "quick", "--out", str(tmp_path / "q"), "--dry-run", "--no-profile-sweeps"]) == 0
    assert "at socket_offset" not in capsys.readouterr().out


def test_a_dry_run_calibrates_only_what_this_machines_records_in_the_folder_do_not_time(tmp_path, monkeypatch,
                                                                                      capsys):
    from phaforce_bench.app.cli import main
    from phaforce_bench.app.runner import rates
    from phaforce_bench.lib.machine import machine_description

    asked = []
    monkeypatch.setattr(rates, "calibrate", lambda jobs, *a, **k: asked.append([j.name for j in jobs]) or
                        {j.name: 1.0 for j in jobs})
    out = tmp_path / "q"
    shutil.copytree(Path(__file__).resolve().parents[1] / "results" / "quick", out)  # as a fresh clone has it
    record = json.loads((out / "run.json").read_text())
    first = record["sessions"][0]  # the committed run of the 8 jobs (512 s), made before records named the CPU family
    assert first["jobs_run"] == 8 and "family" not in first["machine"]
    for session in record["sessions"]:  # every session of a machine whose description names no CPU family
        session["machine"] = first["machine"]
    (out / "run.json").write_text(json.dumps(record))
    argv = ["run", "--profile", "quick", "--out", str(out), "--dry-run", "--no-profile-sweeps"]
    assert main(argv) == 0  # not this machine's for sure: every job calibrated
    assert len(asked[-1]) == 8 and "calibrating: 8 jobs" in capsys.readouterr().out
    record["sessions"] = [dict(first, machine=machine_description())]
    (out / "run.json").write_text(json.dumps(record))
    assert main(argv) == 0 and len(asked) == 1  # every job timed here before: no calibration
    assert "ETA 0:08:" in capsys.readouterr().out.splitlines()[-1]  # the committed 512 s, scheduled
