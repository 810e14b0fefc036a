"""Training-seed variance: `run --train-seeds N` trains each method N times on the same data and evaluates each on the
same trial seeds; the tables pool a cell's seeds (mean and range), the paired test pools the discordant trials of the
seed pairs, the leaderboard ranks by the mean and shows N."""

import json

import pytest

from phaforce_bench.app.runner.plan import RUN_PROFILES, plan_jobs, resolve_profile
from phaforce_bench.reporting.leaderboard import leaderboard
from phaforce_bench.reporting.tables import all_tables, load_outcomes, load_summaries, main_table, paired_table

V3 = {"success_hold_steps": 12, "early_stop": True}


def write_eval(folder, method, task, train_seed, outcomes, name=None):
    """An evaluation's summary and trials as eval writes them: `outcomes` is the success of trials 1000, 1001, ..."""
    run = {"method": method, "profile": "cpu", "task": task, "task_version": "3", "executor_version": 2,
           "protocol": V3, "config_hash": f"recipe-{method}", "train_seed": train_seed}
    stem = folder / (name or f"eval_{method}_{task}{f'_seed{train_seed}' if train_seed else ''}")
    folder.mkdir(parents=True, exist_ok=True)
    k = sum(outcomes)
    stem.with_suffix(".summary.json").write_text(json.dumps({"run": run, "results": {
        "task": task, "trials": len(outcomes), "successes": k, "metrics": {}, "failures_by_phase_reached": {}}}))
    stem.with_suffix(".jsonl").write_text("".join(json.dumps({"trial": i, "seed": 1000 + i, "success": s, "run": run})
                                                  + "\n" for i, s in enumerate(outcomes)))


def test_the_cpu_profile_trains_dp_and_phaforce_three_times_and_the_others_once(tmp_path):
    jobs = {j.name: j for j in plan_jobs(resolve_profile("cpu"), tmp_path)}
    for method in ("dp", "phaforce"):
        assert {f"train {method} on usb", f"train {method} on usb seed 1", f"train {method} on usb seed 2"} <= set(jobs)
    assert "train rdp on usb seed 1" not in jobs and "train dp_force on usb seed 1" not in jobs
    seed2 = jobs["train dp on usb seed 2"]
    assert seed2.argv[-2:] == ["--seed", "2"] and seed2.done == tmp_path / "runs" / "dp_usb_seed2" / "done"
    assert "--seed" not in jobs["train dp on usb"].argv  # seed 0: the profile's own, the one-seed study's names
    derived = jobs["derive phaforce_wo_fast on usb seed 1"]  # w/o Fast from each PhaForce seed, no training
    assert derived.needs == ("train phaforce on usb seed 1",) and str(tmp_path / "runs" / "phaforce_usb_seed1") in \
        derived.argv
    ev = jobs["eval phaforce_wo_fast on wipe-ood seed 2"]
    assert ev.argv[ev.argv.index("--out") + 1].endswith("eval/eval_phaforce_wo_fast_wipe-ood_seed2.jsonl")
    assert ev.argv[ev.argv.index("--seed") + 1] == "1000"  # the same trial seeds for every training seed
    assert "plot phaforce on usb seed 1" not in jobs  # the episode figure: seed 0's
    narrowed = resolve_profile("quick", train_seeds=2)
    assert narrowed.train_seeds == {"dp": 2, "phaforce": 2} and RUN_PROFILES["quick"].train_seeds == {}


def test_tables_show_a_cells_seeds_and_the_pooled_paired_test_matches_a_hand_count(tmp_path):
    # PhaForce seeds 0, 1 and DP seeds 0, 1 on the same four trial seeds
    write_eval(tmp_path, "phaforce", "usb", 0, [True, True, False, True])
    write_eval(tmp_path, "phaforce", "usb", 1, [True, False, False, False])
    write_eval(tmp_path, "dp", "usb", 0, [False, True, False, False])
    write_eval(tmp_path, "dp", "usb", 1, [False, True, True, False])
    write_eval(tmp_path, "rdp", "usb", None, [True, False, False, False])
    files = sorted(tmp_path.glob("*.summary.json"))
    table = main_table(load_summaries(files))
    rows = {r["markdown"][0]: r["markdown"][1:] for r in table.cells}
    assert rows["PhaForce (2 seeds)"][1] == "50 (25-75)" and rows["DP (2 seeds)"][1] == "38 (25-50)"
    assert rows["RDP (1 seed)"][1] == "25 [5, 70]"  # one training run: its Wilson interval
    values = {v["method"]: v for v in table.values}
    assert values["phaforce"]["usb_seeds"] == 2 and values["phaforce"]["usb_sr_min"] == 25
    assert "several training seeds" in table.caption
    # pairs by training seed: (phaforce 0, dp 0): only phaforce on 1000, 1003; only dp none -> 2:0
    #                          (phaforce 1, dp 1): only phaforce on 1000; only dp on 1001, 1002 -> 1:2
    paired = paired_table(load_outcomes(files))
    dp = next(v for v in paired.values if v["method"] == "dp")
    assert (dp["usb_only_reference"], dp["usb_only_method"]) == (3, 2)
    from phaforce_bench.lib.stats import mcnemar_exact

    assert dp["usb_p"] == pytest.approx(mcnemar_exact(3, 2))
    rdp = next(v for v in paired.values if v["method"] == "rdp")  # one seed: paired with PhaForce's first
    assert (rdp["usb_only_reference"], rdp["usb_only_method"]) == (2, 0)
    ours, _ = all_tables(load_summaries(files), outcomes=load_outcomes(files))
    assert {t.name for t in ours} >= {"main", "paired_phaforce"}


def test_a_second_evaluation_of_one_training_seed_is_refused_and_the_leaderboard_shows_the_seed_count(tmp_path):
    from phaforce_bench.reporting.tables import RecordError

    write_eval(tmp_path / "a", "dp", "usb", 0, [True, False])
    write_eval(tmp_path / "a", "dp", "usb", 1, [True, True])
    board = leaderboard([tmp_path / "a"])
    assert board.values[0]["seeds"] == "2" and board.values[0]["usb_sr"] == 75.0
    write_eval(tmp_path / "a", "dp", "usb", 1, [True, True], name="eval_dp_usb_again")
    with pytest.raises(RecordError, match="a second evaluation of dp .* on usb with training seed 1"):
        load_summaries(sorted((tmp_path / "a").glob("*.summary.json")))


@pytest.mark.long
def test_a_toy_study_with_two_training_seeds_trains_two_policies_and_tabulates_both(tmp_path, smoke_run):
    """The real pipeline: two smoke trainings of DP on the same 2 usb demonstrations (train --seed 0 and 1), each
    evaluated on the same trial; one recipe (config hash), two policies, one table cell of 2 seeds."""
    import shutil

    from phaforce_bench.app.runner.plan import RunProfile
    from phaforce_bench.app.runner.report import write_report
    from phaforce_bench.app.runner.scheduler import run_jobs

    _, data = smoke_run("rdp", "usb")  # its 2 usb demonstrations (seeds 0, 1)
    profile = RunProfile("toy", "smoke", tasks=("usb",), methods=("dp",), ablations={}, demos=2, trials=1,
                         workers=2, train_seeds={"dp": 2})
    (tmp_path / "data").mkdir()
    shutil.copy(data, tmp_path / "data" / "usb.hdf5")
    (tmp_path / "data" / "usb.hdf5.done").touch()
    timing = run_jobs(plan_jobs(profile, tmp_path), tmp_path, 2, log=lambda *a: None)
    assert not timing["failed"] and len(timing["finished"]) == 4
    runs = [json.loads(p.read_text()) for p in sorted((tmp_path / "eval").glob("*.summary.json"))]
    assert [r["run"]["train_seed"] for r in runs] == [0, 1]
    assert runs[0]["run"]["config_hash"] == runs[1]["run"]["config_hash"]  # one recipe
    assert runs[0]["run"]["checkpoint_sha256"] != runs[1]["run"]["checkpoint_sha256"]  # two trainings
    tables = tmp_path / "tables"
    tables.mkdir(exist_ok=True)
    # an earlier report's table whose records were since moved aside, and another command's table
    (tables / ".report_tables").write_text("main\npaired_phaforce\n")
    for name in ("paired_phaforce", "change"):
        (tables / f"{name}.md").write_text("| old |\n")
    text = write_report(tmp_path, profile)
    assert "DP (2 seeds)" in text
    assert not (tables / "paired_phaforce.md").exists()  # no table outlives its records
    assert (tables / "change.md").exists() and (tables / "main.md").exists()
    assert "main" in (tables / ".report_tables").read_text().split()
