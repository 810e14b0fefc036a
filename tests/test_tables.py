"""The paper's tables from evaluation records: layouts, intervals, the paper's '--' rule, the three formats, and
the paper's own numbers kept apart."""

import csv
import io
import json

import pytest

from phaforce_bench.reporting import paper_results
from phaforce_bench.lib.stats import mcnemar_exact, wilson_interval
from phaforce_bench.core.registry import METHODS, method_class, method_names, register_method
from phaforce_bench.reporting.tables import (RecordError, ablation_table, all_rows, all_tables, failure_mode_table,
                                   load_outcomes, load_summaries, main_table, method_label, paired_table,
                                   seated_table, paper_ablation_table, paper_main_table, paper_wiping_table,
                                   table_rows, to_csv, to_latex, to_markdown, wiping_table)

WIPING = {"wiping_score": 0.5, "mean_normal_force": 12.34, "over_pressure_ratio": 0.045, "under_pressure_ratio": 0.0022}


def summary(folder, method, task, successes, trials=20, profile="cpu", metrics=None):
    path = folder / f"eval_{method}_{task}.summary.json"
    results = {"task": task, "trials": trials, "successes": successes, "success_rate": successes / trials,
               "metrics": metrics if metrics is not None else (WIPING if task.startswith("wipe") else {}),
               "failures_by_phase_reached": {}}
    path.write_text(json.dumps({"run": {"method": method, "profile": profile, "task": task}, "results": results}))
    return path


@pytest.fixture
def records(tmp_path):
    for task, k in zip(("charger", "usb", "drawer", "wipe-id", "wipe-ood"), (12, 8, 17, 8, 0)):
        summary(tmp_path, "dp", task, k)
    summary(tmp_path, "phaforce", "usb", 13)
    summary(tmp_path, "phaforce_wo_pb", "usb", 5)
    summary(tmp_path, "phaforce_wo_pb", "wipe-ood", 3)
    summary(tmp_path, "my_method", "charger", 20)
    return load_summaries(tmp_path.glob("*.summary.json"))


def rows(table):
    return {r["markdown"][0]: r["markdown"][1:] for r in table.cells}


def test_the_main_table_has_the_papers_columns_intervals_and_an_average_only_over_all_five_tasks(records):
    table = main_table(records)
    assert table.header == ["Method", "Charger", "USB", "Drawer", "Wipe-ID", "Wipe-OOD", "Avg"]
    r = rows(table)
    assert list(r) == ["DP", "PhaForce", "my_method"]  # the paper's order, then an unregistered method by name
    assert "PhaForce (w/o PB)" not in r  # the ablation variants have their own table
    lo, hi = wilson_interval(12, 20)
    assert r["DP"][0] == f"60 [{100 * lo:.0f}, {100 * hi:.0f}]"
    assert r["DP"][-1] == f"{(60 + 40 + 85 + 40 + 0) / 5:.0f}"
    assert r["PhaForce"][1] == "65 [43, 82]" and r["PhaForce"][-1] == "-"  # one task only: no average
    assert r["PhaForce"][0] == "-"  # not evaluated on charger: shown missing, not zero


def test_wiping_cells_follow_the_papers_dash_where_no_trial_succeeded(records):
    r = rows(wiping_table(records, "wipe-ood"))
    assert r["DP"] == ["0 [0, 16]", "-", "12.3", "4.5%", "-"]  # score and under-pressure "--" at SR 0
    r = rows(wiping_table(records, "wipe-id"))
    assert r["DP"] == ["40 [22, 61]", "0.50", "12.3", "4.5%", "0.22%"]


def test_the_ablation_table_lists_the_three_variants_and_the_full_method(records, tmp_path):
    summary(tmp_path, "phaforce_wo_ori", "usb", 7)
    summary(tmp_path, "phaforce_wo_fast", "wipe-ood", 0)
    table = ablation_table(load_summaries(tmp_path.glob("*.summary.json")))  # files by name: fast, ori, pb
    assert [row["markdown"][0] for row in table.cells] == ["PhaForce (w/o PB)", "PhaForce (w/o ORI)",
                                                           "PhaForce (w/o Fast)", "PhaForce"]
    r = rows(table)
    assert r["PhaForce (w/o PB)"] == ["25 [11, 47]", "15 [5, 36]", "0.50"]
    assert r["PhaForce"] == ["65 [43, 82]", "-", "-"]


def test_csv_carries_the_numbers_and_latex_is_booktabs_with_escapes(records):
    table = wiping_table(records, "wipe-id")
    parsed = list(csv.DictReader(io.StringIO(to_csv(table))))
    dp = next(r for r in parsed if r["method"] == "dp")
    assert float(dp["sr"]) == 40 and float(dp["mean_normal_force"]) == 12.34 and int(dp["successes"]) == 8
    assert float(dp["under_pressure_pct"]) == pytest.approx(0.22)
    tex = to_latex(table)
    assert tex.startswith(r"\begin{tabular}{lccccc}") and tex.endswith(r"\end{tabular}")
    assert [line for line in tex.splitlines() if line in (r"\toprule", r"\midrule", r"\bottomrule")] == \
        [r"\toprule", r"\midrule", r"\bottomrule"]
    assert r"DP & 40 & 0.50 & 12.3 & 4.5\% & 0.22\% \\" in tex  # LaTeX prints the rate alone, like the paper
    assert r"$\overline{F_n}$" in tex
    md = to_markdown(table)
    assert md.splitlines()[0] == "| Method | SR | Score | F_n (N) | Over | Under |"


def test_the_papers_tables_hold_the_papers_numbers_in_the_same_layout(records):
    assert to_markdown(paper_main_table()).splitlines()[0] == to_markdown(main_table(records)).splitlines()[0]
    r = rows(paper_main_table())
    assert r["PhaForce"] == ["80", "85", "85", "95", "85", "86"] and r["RDP"][-1] == "66"
    r = rows(paper_wiping_table("wipe-ood"))
    assert r["RDP"] == ["75", "0.65", "9.2", "7.2%", "0.22%"] and r["DP"] == ["0", "-", "46.2", "85.3%", "-"]
    assert rows(paper_ablation_table())["PhaForce (w/o PB)"] == ["25", "45", "0.60"]
    assert "not this benchmark's" in paper_main_table().caption
    for method, sr in paper_results.MAIN.items():  # the paper's averages are the means of its rows
        assert abs(sum(sr[t] for t in paper_results.TASK_COLUMNS) / 5 - sr["avg"]) <= 0.5, method


def test_summaries_that_cannot_make_a_table_are_named(tmp_path):
    summary(tmp_path, "dp", "usb", 3)
    (tmp_path / "copy.summary.json").write_text((tmp_path / "eval_dp_usb.summary.json").read_text())
    with pytest.raises(RecordError, match=r"eval_dp_usb.summary.json: a second evaluation of dp \(cpu\) on usb"):
        load_summaries(sorted(tmp_path.glob("*.summary.json")))
    old = tmp_path / "old.summary.json"
    old.write_text(json.dumps({"results": {}}))
    with pytest.raises(RecordError, match="old.summary.json: no run record"):
        load_summaries([old])
    bad = tmp_path / "bad.summary.json"
    bad.write_text("{")
    with pytest.raises(RecordError, match="bad.summary.json: not a readable summary JSON"):
        load_summaries([bad])
    mixed = {("dp", "cpu"): {}, ("dp", "quick"): {}}
    with pytest.raises(RecordError, match=r"several profiles \['cpu', 'quick'\]"):
        main_table(mixed)


def test_the_failure_mode_table_counts_each_methods_failed_plug_in_trials_by_mode(tmp_path):
    modes = {"slip": 1, "partial_insertion": 2, "stagnation": 4, "other": 0}
    path = summary(tmp_path, "phaforce", "usb", 13)
    record = json.loads(path.read_text())
    record["results"]["failure_modes"] = modes
    path.write_text(json.dumps(record))
    summary(tmp_path, "dp", "usb", 10)  # evaluated before failure modes were recorded
    table = failure_mode_table(load_summaries(tmp_path.glob("*.summary.json")))
    assert table.header == ["Method", "USB: slip", "USB: partial insertion", "USB: stagnation", "USB: other"]
    r = rows(table)
    assert r["PhaForce"] == ["1", "2", "4", "0"] and r["DP"] == ["-"] * 4
    assert sum(modes.values()) == 20 - 13  # (the fixture's counts add up to the failed trials)


def test_the_seated_table_counts_trials_seated_at_the_end_and_at_any_step(tmp_path):
    summary(tmp_path, "phaforce", "usb", 10, metrics={"success_once": 0.85})  # 17 of 20 seated at some step
    summary(tmp_path, "dp", "usb", 12, metrics={"success_once": 0.6})
    summary(tmp_path, "dp", "charger", 14, metrics={})  # evaluated before success_once was recorded
    summary(tmp_path, "phaforce", "charger", 19, metrics={"success_once": 1.0})
    table = seated_table(load_summaries(tmp_path.glob("*.summary.json")))
    r = rows(table)
    assert table.header[1:4] == ["Charger: end", "Charger: any step", "Charger: lost"]
    assert seated_table(load_summaries([tmp_path / "eval_dp_usb.summary.json"])).header[1:] == [
        "USB: end", "USB: any step", "USB: lost"]  # a task no record measured is no column
    assert r["PhaForce"] == ["19", "20", "1", "10", "17", "7"] and r["DP"] == ["-"] * 3 + ["12", "12", "0"]
    values = {v["method"]: v for v in table.values}
    assert values["dp"]["usb_lost"] == 0 and values["phaforce"]["usb_any_step"] == 17


def test_the_tables_command_writes_every_table_in_three_formats_and_names_a_missing_folder(records, tmp_path, capsys):
    from phaforce_bench.app.cli import main

    folder = next(iter(tmp_path.glob("*.summary.json"))).parent
    assert main(["tables", str(folder), "--out", str(tmp_path / "tables")]) == 0
    out = capsys.readouterr().out
    assert "## This benchmark (simulation)" in out and "## The paper (real robot), for comparison" in out
    names = {p.stem for p in (tmp_path / "tables").glob("*.tex")}
    assert names == {"main", "rank_agreement", "wiping_wipe-id", "wiping_wipe-ood", "ablation", "variants", "paper_main",
                     "paper_wiping_wipe-id", "paper_wiping_wipe-ood", "paper_ablation"}
    assert all((tmp_path / "tables" / f"{n}{s}").exists() for n in names for s in (".md", ".csv"))
    assert main(["tables", str(tmp_path / "nowhere")]) == 2
    assert "nowhere: no such summary file or results folder" in capsys.readouterr().err


def test_the_success_rate_bars_are_drawn_from_the_main_table(records, tmp_path):
    from phaforce_bench.reporting.plots import plot_success_rates

    out = tmp_path / "sr.png"
    plot_success_rates(main_table(records), out)
    assert out.stat().st_size > 10_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="nothing to plot"):
        plot_success_rates(main_table({}), tmp_path / "none.png")


def test_the_force_histograms_are_drawn_per_method(tmp_path):
    from phaforce_bench.reporting.plots import plot_force_histograms

    edges = list(range(0, 61)) + [1e6]
    counts = [0] * 61
    counts[12], counts[30] = 30, 5
    by_method = {"phaforce": {"histograms": {"normal_force": {"edges": edges, "counts": counts}}},
                 "dp": {"metrics": {}}}  # evaluated before histograms were recorded: left out
    plot_force_histograms(by_method, "wipe-ood", tmp_path / "fn.png")
    assert (tmp_path / "fn.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="holds a 'normal_force' histogram"):
        plot_force_histograms({"dp": {"metrics": {}}}, "wipe-ood", tmp_path / "none.png")


def test_a_sweep_is_a_table_of_success_and_force_per_value_and_a_plot(tmp_path):
    from phaforce_bench.reporting.plots import plot_sweep
    from phaforce_bench.reporting.tables import sweep_table

    points = {}
    for value, k in ((0.0, 12), (0.02, 6), (0.04, 0)):
        folder = tmp_path / f"board_raise={value:g}"
        summary(folder.mkdir() or folder, "dp", "wipe-id", k)
        summary(folder, "phaforce", "wipe-id", 10)
        points[value] = load_summaries(folder.glob("*.summary.json"))
    table = sweep_table(points, "board_raise", "wipe-id")
    assert table.header == ["Method", "board_raise=0", "board_raise=0.02", "board_raise=0.04"]
    assert rows(table)["DP"] == ["60 [39, 78] (12.3 N)", "30 [15, 52] (12.3 N)", "0 [0, 16] (12.3 N)"]
    assert [r["markdown"][0] for r in table.cells] == ["DP", "PhaForce"]  # each method once
    plot_sweep(table, "board_raise", tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").stat().st_size > 10_000


def trials_file(folder, method, task, outcomes, profile="cpu", seed=1000):
    """The per-trial JSONL beside a summary: trial i on seed + i, solved where outcomes[i]."""
    run = {"method": method, "profile": profile, "task": task}
    lines = [json.dumps({"trial": i, "seed": seed + i, "success": ok, "run": run}) for i, ok in enumerate(outcomes)]
    (folder / f"eval_{method}_{task}.jsonl").write_text("\n".join(lines) + "\n")
    return summary(folder, method, task, sum(outcomes), trials=len(outcomes), profile=profile)


def test_mcnemars_exact_test_is_the_two_sided_binomial_on_the_discordant_trials():
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(5, 0) == pytest.approx(2 / 32) == mcnemar_exact(0, 5)
    assert mcnemar_exact(11, 0) == pytest.approx(2 / 2 ** 11)
    assert mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(6, 2) == pytest.approx(2 * 37 / 256)


def test_the_paired_table_counts_the_trials_only_one_method_solved_on_the_same_seeds(tmp_path):
    ref = [True] * 15 + [False] * 5
    trials_file(tmp_path, "phaforce", "charger", ref)
    trials_file(tmp_path, "dp", "charger", [True] * 10 + [False] * 8 + [True] * 2)  # 5 only PhaForce, 2 only DP
    trials_file(tmp_path, "phaforce_wo_fast", "charger", ref)
    trials_file(tmp_path, "dp", "usb", [True] * 20)  # PhaForce not evaluated on usb: no pair
    files = sorted(tmp_path.glob("*.summary.json"))
    table = paired_table(load_outcomes(files))
    r = rows(table)
    assert "PhaForce" not in r and r["DP"][:2] == [f"5:2 (p {mcnemar_exact(5, 2):.2g})", "-"]
    assert r["PhaForce (w/o Fast)"][0] == "0:0 (p 1)"
    dp = next(v for v in table.values if v["method"] == "dp")
    assert (dp["charger_only_reference"], dp["charger_only_method"]) == (5, 2)
    ours, _ = all_tables(load_summaries(files), outcomes=load_outcomes(files))
    assert "paired_phaforce" in [t.name for t in ours]
    trials_file(tmp_path, "dp", "charger", [True] * 19)  # one seed short: not a paired comparison
    with pytest.raises(RecordError, match="different seeds"):
        paired_table(load_outcomes(files))


def test_a_narrowed_runs_tables_leave_out_the_methods_it_did_not_evaluate(tmp_path):
    summary(tmp_path, "dp", "charger", 8)
    summary(tmp_path, "phaforce", "charger", 14)
    summary(tmp_path, "phaforce_wo_fast", "charger", 6)
    ours, _ = all_tables(load_summaries(tmp_path.glob("*.summary.json")))
    by_name = {t.name: rows(t) for t in ours}
    assert list(by_name["main"]) == ["DP", "PhaForce"]  # no all-"-" rows for DP (force-concat) and RDP
    assert list(by_name["variants"]) == ["PhaForce (w/o Fast)", "PhaForce"]  # the variant's task beyond the paper's
    assert by_name["variants"]["PhaForce (w/o Fast)"][0] == "30 [15, 52]"


def test_the_projects_methods_declare_the_papers_rows_in_its_order_with_its_labels():
    project = [m for m in method_names() if method_class(m).table_order is not None]
    assert table_rows(project, "main") == list(paper_results.MAIN)  # DP, DP (force-concat), RDP, PhaForce
    assert table_rows(project, "wiping") == list(paper_results.WIPING["wipe-ood"])  # ... w/o Fast, PhaForce
    assert table_rows(project, "ablation") == list(paper_results.ABLATION)  # the three variants, then PhaForce
    assert [method_label(m) for m in all_rows(project)] == [
        "DP", "DP (force-concat)", "RDP", "PhaForce", "PhaForce (w/o PB)", "PhaForce (w/o ORI)", "PhaForce (w/o Fast)"]


def test_a_subclass_that_names_a_new_method_does_not_take_over_its_parents_row():
    class TunedDP(method_class("dp")):
        name = "tuned_dp"

    assert (TunedDP.label, TunedDP.table_order, TunedDP.tables) == ("tuned_dp", None, ("main", "wiping"))


def test_a_record_of_a_method_no_longer_registered_tabulates_under_its_name(tmp_path):
    from phaforce_bench.core.policy import Policy

    @register_method
    class Retired(Policy):
        name = "retired_method"
        label = "Retired"

    assert method_label("retired_method") == "Retired"
    METHODS.forget("retired_method")  # e.g. its package uninstalled since the evaluation
    summary(tmp_path, "retired_method", "wipe-id", 5)
    summary(tmp_path, "dp", "wipe-id", 8)
    ours, _ = all_tables(load_summaries(tmp_path.glob("*.summary.json")))
    by_name = {t.name: rows(t) for t in ours}
    assert list(by_name["main"]) == list(by_name["wiping_wipe-id"]) == ["DP", "retired_method"]
    assert by_name["main"]["retired_method"][3] == "25 [11, 47]"


def test_the_change_table_holds_each_cell_before_and_after_with_the_change_and_the_rank(tmp_path, capsys):
    """tables NEW --against OLD (protocol v2 against v3): the cells both evaluate, each set's rate, the change in
    points and the rank among those methods per task; a rank that flips shows."""
    from phaforce_bench.app.cli import main

    old, new = tmp_path / "v2", tmp_path / "v3"
    old.mkdir(), new.mkdir()
    for method, k in (("dp", 14), ("phaforce", 19), ("rdp", 15)):
        summary(old, method, "charger", k)
    summary(old, "dp", "usb", 12)
    summary(new, "dp", "charger", 16)
    summary(new, "phaforce", "charger", 13)  # below DP now: the ranking changes
    summary(new, "dp", "drawer", 17)  # not in the old set: left out
    assert main(["tables", str(new), "--against", str(old), "--labels", "v2", "v3", "--out", str(tmp_path / "t")]) == 0
    table = capsys.readouterr().out
    assert "| DP | Charger | 70 [48, 85] | 80 [58, 92] | +10 | 2 -> 1 |" in table
    assert "| PhaForce | Charger | 95 [76, 99] | 65 [43, 82] | -30 | 1 -> 2 |" in table
    assert "USB" not in table and "Drawer" not in table and "RDP" not in table
    with (tmp_path / "t" / "change.csv").open() as f:
        rows_ = list(csv.DictReader(f))
    assert [(r["method"], r["task"], float(r["change"])) for r in rows_] == [("dp", "charger", 10.0),
                                                                           ("phaforce", "charger", -30.0)]


def test_fill_puts_each_marked_file_between_its_markers_and_leaves_the_rest(tmp_path):
    from phaforce_bench.reporting.readme import fill_tables

    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "a.md").write_text("| A |\n|---|\n| 1 |\n")
    (tmp_path / "t" / "b.md").write_text("| B |\n|---|\n| 2 |\n")
    text = ("# Results\n\nold A:\n<!-- table: t/a.md -->\n| A |\n|---|\n| 0 |\n<!-- /table -->\n\nprose\n"
            "<!-- table: t/b.md -->\n<!-- /table -->\n| not marked |\n")
    filled = fill_tables(text, tmp_path)
    assert filled == ("# Results\n\nold A:\n<!-- table: t/a.md -->\n| A |\n|---|\n| 1 |\n<!-- /table -->\n\nprose\n"
                      "<!-- table: t/b.md -->\n| B |\n|---|\n| 2 |\n<!-- /table -->\n| not marked |\n")
    assert fill_tables(filled, tmp_path) == filled


@pytest.mark.parametrize("text, error, words", [
    ("x\n<!-- table: t/a.md -->\n| A |\n", ValueError, "line 2: <!-- table: t/a.md --> is never closed"),
    ("x\n<!-- /table -->\n", ValueError, "line 2: <!-- /table --> without"),
    ("<!-- table: t/a.md -->\n<!-- table: t/a.md -->\n<!-- /table -->\n", ValueError, "line 2: a table marker inside"),
    ("\n<!-- table: t/gone.md -->\n<!-- /table -->\n", FileNotFoundError, "line 2: t/gone.md: no such table file"),
])
def test_fill_names_the_line_of_a_broken_marker_and_a_missing_file(tmp_path, text, error, words):
    from phaforce_bench.reporting.readme import fill_tables

    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "a.md").write_text("| A |\n")
    with pytest.raises(error, match=words.replace("|", r"\|")) as e:
        fill_tables(text, tmp_path, source="README.md")
    assert "README.md" in str(e.value)


def test_tables_fill_from_the_command_line(tmp_path, capsys):
    from phaforce_bench.app.cli import main as cli

    (tmp_path / "a.md").write_text("| A |\n")
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- table: a.md -->\n<!-- /table -->\n")
    assert cli(["tables", "--fill", str(doc)]) in (0, None)
    assert doc.read_text() == "<!-- table: a.md -->\n| A |\n<!-- /table -->\n"
    assert cli(["tables"]) == 2
    assert "--fill" in capsys.readouterr().err
