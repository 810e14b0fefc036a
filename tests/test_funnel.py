"""Where trials stop: each task's funnel (TaskSpec.funnel) read from its evaluate() dicts, counted in the records and
tabulated per method; and the rank agreement of the benchmark's success rates with the paper's (Kendall's tau-b)."""

import json

import numpy as np
import pytest

from phaforce_bench.core.registry import get_task
from phaforce_bench.lib.stats import kendall_tau_b
from phaforce_bench.reporting import paper_results
from phaforce_bench.reporting.summary import pool_train_seeds
from phaforce_bench.reporting.tables import all_tables, funnel_tables, load_summaries, rank_agreement_table


# ------------------------------------------------------------------------------------------------ Kendall's tau-b
def test_kendall_tau_b_counts_concordant_and_discordant_pairs_and_divides_by_the_untied_ones():
    assert kendall_tau_b([1, 2, 3, 4], [10, 20, 30, 40]) == 1.0
    assert kendall_tau_b([1, 2, 3, 4], [4, 3, 2, 1]) == -1.0
    assert kendall_tau_b([1, 2, 3, 4], [1, 3, 2, 4]) == pytest.approx((5 - 1) / 6)  # one swapped pair of six
    # x ties one pair (1, 1), y ties one (2, 2); of the other 5 pairs 4 are discordant, 0 concordant, plus the two
    # one-sided ties: tau-b = (0 - 4) / sqrt((4 + 1) * (4 + 1))
    assert kendall_tau_b([1, 1, 2, 3], [3, 2, 2, 1]) == pytest.approx(-4 / 5)
    assert np.isnan(kendall_tau_b([1], [2])) and np.isnan(kendall_tau_b([1, 1], [1, 2]))
    with pytest.raises(ValueError, match="paired values"):
        kendall_tau_b([1, 2], [1])


WIPING = {"wiping_score": 0.5, "mean_normal_force": 12.0, "over_pressure_ratio": 0.05, "under_pressure_ratio": 0.01}


def _summary(folder, method, task, successes, funnel=None, train_seed=None, trials=20):
    results = {"task": task, "trials": trials, "successes": successes, "success_rate": successes / trials,
               "metrics": WIPING if task.startswith("wipe") else {}, "failures_by_phase_reached": {}}
    if funnel is not None:
        results["funnel"] = funnel
    run = {"method": method, "profile": "cpu", "task": task}
    name = f"eval_{method}_{task}"
    if train_seed is not None:
        run["train_seed"] = train_seed
        name += f"_seed{train_seed}"
    path = folder / f"{name}.summary.json"
    path.write_text(json.dumps({"run": run, "results": results}, sort_keys=True))  # sorted, as the runner writes
    return path


def test_the_rank_agreement_is_one_where_the_benchmark_orders_the_methods_as_the_paper_and_minus_one_reversed(tmp_path):
    charger = {m: paper_results.MAIN[m]["charger"] for m in ("dp", "rdp", "phaforce")}  # 20, 50, 80
    same, reverse = tmp_path / "same", tmp_path / "reverse"
    same.mkdir(), reverse.mkdir()
    for m, sr in charger.items():
        _summary(same, m, "charger", sr // 5)
        _summary(reverse, m, "charger", 20 - sr // 5)
    rows = {v["task"]: v for v in rank_agreement_table(load_summaries(same.glob("*.json"))).values}
    assert rows["charger"]["tau_b"] == 1.0 and rows["charger"]["methods"] == 3
    assert rows["usb"]["tau_b"] is None and rows["usb"]["methods"] == 0  # nothing evaluated: no figure
    assert rows["overall"]["tau_b"] == 1.0 and rows["overall"]["tasks"] == "charger"  # over the tasks all have
    rows = {v["task"]: v for v in rank_agreement_table(load_summaries(reverse.glob("*.json"))).values}
    assert rows["charger"]["tau_b"] == -1.0


def test_the_rank_agreement_uses_each_cells_mean_over_training_seeds(tmp_path):
    # DP's two seeds average 60 %, above RDP's 50 % though one seed alone (30 %) is below it: the paper has DP 20, RDP 50
    _summary(tmp_path, "dp", "usb", 6, train_seed=0)
    _summary(tmp_path, "dp", "usb", 18, train_seed=1)
    _summary(tmp_path, "rdp", "usb", 10)
    rows = {v["task"]: v for v in rank_agreement_table(load_summaries(tmp_path.glob("*.json"))).values}
    assert rows["usb"]["tau_b"] == -1.0


# ------------------------------------------------------------------------------------------------------- the funnel
def test_the_funnel_table_counts_each_methods_trials_per_milestone_in_the_tasks_order_pooled_over_seeds(tmp_path):
    names = [m.name for m in get_task("wipe-id").funnel]
    assert names == ["grasped", "on_board", "pressed", "erased_half", "erased_95", "lifted_holding"]
    counts = dict(zip(names, (20, 14, 13, 9, 2, 7)))
    _summary(tmp_path, "dp", "wipe-id", 6, funnel=counts, train_seed=0)
    _summary(tmp_path, "dp", "wipe-id", 8, funnel=dict(counts, grasped=18), train_seed=1)
    _summary(tmp_path, "rdp", "wipe-id", 1, funnel={**counts, "pressed": 3})
    _summary(tmp_path, "rdp", "charger", 5)  # a record made before the funnel: no table of its own
    summaries = load_summaries(tmp_path.glob("*.json"))
    (table,) = funnel_tables(summaries)
    assert table.name == "funnel_wipe-id"
    assert table.header == ["Method", "Trials", "grasped", "on board", "pressed", "erased half", "erased 95",
                            "lifted holding", "Success"]
    rows = {r["markdown"][0]: r["markdown"][1:] for r in table.cells}
    assert rows["DP (2 seeds)"] == ["40", "38", "28", "26", "18", "4", "14", "14"]  # the two seeds summed
    assert rows["RDP (1 seed)"] == ["20", "20", "14", "3", "9", "2", "7", "1"]
    ours, _ = all_tables(summaries)
    assert "funnel_wipe-id" in [t.name for t in ours]


def test_pooling_training_seeds_sums_their_funnels_and_a_seed_without_one_leaves_it_out():
    a = {"task": "usb", "trials": 20, "successes": 5, "metrics": {}, "funnel": {"at_socket": 18, "seated": 6}}
    b = {**a, "funnel": {"at_socket": 16, "seated": 7}}
    assert pool_train_seeds({0: a, 1: b})["funnel"] == {"at_socket": 34, "seated": 13}
    old = {k: v for k, v in a.items() if k != "funnel"}
    assert "funnel" not in pool_train_seeds({0: a, 1: old})


@pytest.mark.parametrize("task", ["charger", "drawer", "wipe-id"])
def test_the_expert_reaches_every_milestone_of_its_tasks_funnel_in_order(task):
    """The funnel's tests read the task's own evaluate() dicts: an expert demonstration passes each milestone, each no
    earlier than the one before (a milestone out of order, or one the expert never reaches, is a wrong test)."""
    from phaforce_bench.core.rollout import rollout_expert
    from phaforce_bench.core.scoring import trial_funnel

    spec = get_task(task)
    env = spec.make_env()
    try:
        for seed in (0, 1):
            episode = rollout_expert(env, spec, seed, record_images=False)
            assert episode.success, f"the {task} expert failed at seed {seed}"
            steps = list(trial_funnel(spec, episode.evaluations).values())
            assert None not in steps, f"{task} seed {seed}: a milestone never reached: {steps}"
            assert steps == sorted(steps), f"{task} seed {seed}: milestones out of order: {steps}"
    finally:
        env.close()
