"""The offline diagnostics (`phaforce-bench diag`): they read records and runs, roll nothing out. A rerun that
differs from its record is found and named; a paired comparison counts the discordant trials; a PhaForce and an
RDP run are measured on their held-out demonstrations, and a run or a split that cannot be measured is refused
naming the option."""

import json
import math
import shutil
from pathlib import Path

import h5py
import pytest

from phaforce_bench.app.cli import main as cli
from phaforce_bench.lib.stats import format_rate, mcnemar_exact

ROOT = Path(__file__).resolve().parents[1]
CPU_EVAL = ROOT / "results" / "archive" / "protocol_v2" / "cpu" / "eval"  # the cpu study of protocol v2


def write_trials(folder, method, task, outcomes, metrics=None, profile="cpu"):
    """eval_<method>_<task>.jsonl (and its summary) as `phaforce-bench eval` writes them; outcomes: {seed: success}."""
    folder.mkdir(parents=True, exist_ok=True)
    run = {"method": method, "profile": profile, "task": task}
    rows = [{"trial": i, "seed": seed, "success": ok, "metrics": {"success": float(ok), **(metrics or {}).get(seed, {})},
             "run": run} for i, (seed, ok) in enumerate(outcomes.items())]
    (folder / f"eval_{method}_{task}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    results = {"task": task, "trials": len(rows), "successes": sum(outcomes.values()), "metrics": {},
               "failures_by_phase_reached": {}}
    (folder / f"eval_{method}_{task}.summary.json").write_text(json.dumps({"run": run, "results": results}))


def table_rows(text):
    """The body rows of a Markdown table as lists of cells."""
    return [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()[2:] if line.startswith("|")]


# ---------------------------------------------------------------------------------------------- compare-records
def test_compare_records_finds_the_first_trial_that_differs(tmp_path, capsys):
    seeds = {1000: True, 1001: False, 1002: True}
    nan = {s: {"mean_normal_force": float("nan")} for s in seeds}  # a trial that never wipes: NaN on both sides
    write_trials(tmp_path / "a", "dp", "usb", seeds, nan)
    write_trials(tmp_path / "b", "dp", "usb", seeds, {**nan, 1002: {"mean_normal_force": 3.0}})
    write_trials(tmp_path / "a", "rdp", "usb", seeds, {1000: {"success_once": 1.0}})
    write_trials(tmp_path / "b", "rdp", "usb", seeds)
    with pytest.raises(SystemExit) as exit_:
        cli(["diag", "compare-records", str(tmp_path / "a"), str(tmp_path / "b")])
    assert exit_.value.code == 1
    rows = {r[0]: r[1:] for r in table_rows(capsys.readouterr().out)}
    assert rows["dp_usb"] == ["3", "2", "1002", "-"]  # NaN equals NaN; the third seed's F_n differs
    assert rows["rdp_usb"] == ["3", "3", "-", "success_once"]  # a metric one record lacks is named, not compared


def test_committed_cpu_records_agree_with_themselves(capsys):
    assert cli(["diag", "compare-records", str(CPU_EVAL), str(CPU_EVAL)]) == 0
    rows = table_rows(capsys.readouterr().out)
    assert len(rows) == len(list(CPU_EVAL.glob("eval_*.jsonl"))) == 27
    assert all(r[1] == r[2] == "20" and r[3] == "-" for r in rows)


def test_compare_records_names_a_missing_folder(tmp_path, capsys):
    assert cli(["diag", "compare-records", str(CPU_EVAL), str(tmp_path / "nowhere")]) == 2
    assert "nowhere: no such results folder" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------------ paired
def test_paired_counts_the_trials_only_one_method_solved(tmp_path, capsys):
    write_trials(tmp_path, "phaforce", "usb", {1000: True, 1001: True, 1002: True, 1003: False})
    write_trials(tmp_path, "dp", "usb", {1000: True, 1001: False, 1002: False, 1003: True})
    write_trials(tmp_path / "diagnostics", "variant", "usb", {1000: False, 1001: False, 1002: False, 1003: False})
    assert cli(["diag", "paired", "phaforce", "dp", "--results", str(tmp_path)]) == 0
    assert table_rows(capsys.readouterr().out) == [["usb", "3/4", "2/4", "2", "1", f"{mcnemar_exact(2, 1):.3f}"]]
    # "folder/name" reads a diagnostic's records; a task neither has is left out
    assert cli(["diag", "paired", "phaforce", "diagnostics/variant", "--results", str(tmp_path), "--tasks", "usb",
                "drawer"]) == 0
    assert table_rows(capsys.readouterr().out) == [["usb", "3/4", "0/4", "3", "0", f"{mcnemar_exact(3, 0):.3f}"]]


def test_paired_refuses_evaluations_on_different_seeds(tmp_path, capsys):
    write_trials(tmp_path, "phaforce", "usb", {1000: True, 1001: True})
    write_trials(tmp_path, "dp", "usb", {1000: True, 2001: True})
    assert cli(["diag", "paired", "phaforce", "dp", "--results", str(tmp_path)]) == 2
    assert "phaforce and dp on usb were evaluated on different seeds" in capsys.readouterr().err


# -------------------------------------------------------------------------------------------------- eval-table
def test_eval_table_has_one_row_per_method_with_its_recorded_rates(capsys):
    assert cli(["diag", "eval-table", str(CPU_EVAL)]) == 0
    out = capsys.readouterr().out
    header, rows = out.splitlines()[0], {(r[0], r[1]): r[2:] for r in table_rows(out.split("\n\n")[0])}
    tasks = [c.strip() for c in header.strip("|").split("|")][2:]
    summary = json.loads((CPU_EVAL / "eval_dp_usb.summary.json").read_text())["results"]
    assert rows[("dp", "cpu")][tasks.index("usb")] == format_rate(summary["successes"], summary["trials"])
    methods = {json.loads(p.read_text())["run"]["method"] for p in CPU_EVAL.glob("eval_*.summary.json")}
    assert {m for m, _ in rows} == methods and len(rows) == len(methods)  # one profile here: one row per method
    assert "Failed trials by the furthest phase they reached" in out


# -------------------------------------------------------------------------------------------------- mechanisms
def test_mechanisms_of_a_phaforce_run_on_its_held_out_demos(smoke_run, tmp_path, capsys):
    run, data = smoke_run("phaforce", "usb")
    out = tmp_path / "mechanisms_usb.json"
    assert cli(["diag", "mechanisms", "--run", str(run), "--data", str(data), "--out", str(out)]) == 0
    printed, record = json.loads(capsys.readouterr().out), json.loads(out.read_text())
    assert printed.keys() == record.keys()  # what is printed is what --out holds
    assert (record["method"], record["task"], record["held_out_demos"]) == ("phaforce", "usb", 1)
    assert record["steps"] > 0 and 0.0 <= record["alpha"] <= 2.0  # alpha clipped to [ALPHA_MIN, ALPHA_MAX]
    assert math.isnan(record["contact_auc_future"]) or 0.0 <= record["contact_auc_future"] <= 1.0
    assert record["fast_rel_l1"] >= 0.0  # PhaForce has its Fast corrector: measured against the teacher
    assert set(record["fast_wrench_gain"]) == {"x", "y", "z", "yaw"}  # usb's routed channels (search x y yaw, insert z)
    assert record["command"].startswith("phaforce-bench diag mechanisms --run ")
    assert cli(["diag", "mechanisms", "--table", str(out)]) == 0
    assert table_rows(capsys.readouterr().out)[0][0] == "usb"


def test_mechanisms_of_an_rdp_run_and_a_split_too_small_to_swap(smoke_run, tmp_path, capsys):
    run, data = smoke_run("rdp", "usb")
    # two demos hold out one: the wrench swap needs a chunk of a second held-out episode
    assert cli(["diag", "mechanisms", "--run", str(run), "--data", str(data)]) == 2
    assert f"--data {data}: the run's held-out split holds 1 demonstration" in capsys.readouterr().err
    many = tmp_path / "usb16.hdf5"  # 16 demos (copies of the two), of which the split holds out two
    shutil.copy(data, many)
    with h5py.File(many, "a") as f:
        for i in range(2, 16):
            f.copy(f[f"data/demo_{i % 2}"], f"data/demo_{i}")
    out = tmp_path / "rdp_usb.json"
    assert cli(["diag", "mechanisms", "--run", str(run), "--data", str(many), "--out", str(out)]) == 0
    capsys.readouterr()
    record = json.loads(out.read_text())
    assert (record["method"], record["held_out_demos"]) == ("rdp", 2) and record["chunks"] > 0
    assert record["recon_pos_mm"] >= 0.0 and record["swap_pos_mm"] >= 0.0
    assert record["latent_numbers"] < record["chunk_numbers"]  # the tokenizer compresses the chunk
    assert cli(["diag", "mechanisms", "--table", str(out)]) == 0
    assert table_rows(capsys.readouterr().out)[0][0] == "usb"


def test_mechanisms_refuses_what_it_cannot_measure(tmp_path, capsys):
    assert cli(["diag", "mechanisms", "--run", str(tmp_path), "--data", str(tmp_path / "x.hdf5")]) == 2
    assert f"--run {tmp_path}: no policy.pt in it" in capsys.readouterr().err
    assert cli(["diag", "mechanisms", "--data", "data/usb.hdf5"]) == 2
    assert "give --run RUN and --data DATA" in capsys.readouterr().err
    phaforce = ROOT / "results" / "phaforce" / "mechanisms_usb.json"
    rdp = ROOT / "results" / "rdp" / "mechanisms_usb.json"
    assert cli(["diag", "mechanisms", "--table", str(phaforce), str(rdp)]) == 2
    assert "PhaForce and RDP measurements mixed" in capsys.readouterr().err


def test_the_fast_wrench_gain_is_one_for_a_corrector_that_is_its_teacher_and_zero_for_a_constant_one():
    import numpy as np
    import torch

    from phaforce_bench.app.diag.phaforce_mechanisms import wrench_gains
    from phaforce_bench.lib.spec import ALPHA, force_tracking_teacher

    teacher = force_tracking_teacher(-12.0)

    class Identity:
        def normalize(self, key, x):
            return x

    class Probe:  # routes z in its one phase; its Fast reads the newest wrench sample, or nothing
        normalizer, subspace_masks = Identity(), torch.tensor([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
        task = type("Task", (), {"teacher_targets": staticmethod(lambda w: teacher(w)[None])})

        def __init__(self, reads_wrench):
            self.reads_wrench = reads_wrench

        def channel_residual(self, wrench, proprio, proprio_raw, history, p_c, belief):
            c = torch.zeros(len(wrench), 6)
            c[:, 2] = ALPHA[2] * (wrench[:, -1, 2] + 12.0) if self.reads_wrench else -3e-4
            return c

    wrench = torch.randn(50, 36, 6) * 3 - torch.tensor([0.0, 0.0, 18.0, 0.0, 0.0, 0.0])
    p_c, belief = torch.ones(50), torch.ones(50, 1)
    for reads, expected in ((True, 1.0), (False, 0.0)):
        fast, taught = wrench_gains(Probe(reads), wrench, None, None, None, p_c, belief)[2]
        assert fast / taught == pytest.approx(expected, abs=1e-5)
    p_c[:] = 0.2  # CAP off contact: the channel is not routed, nothing is measured
    assert wrench_gains(Probe(True), wrench, None, None, None, p_c, belief)[2] == (0.0, 0.0)
