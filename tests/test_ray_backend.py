"""`run --backend ray` (issue 24): the toy study's job graph as Ray tasks on a local Ray instance gives the local
backend's records and tables for the same seeds. Skipped where the optional extra is not installed."""

import json
import shutil

import pytest

from phaforce_bench.app.runner.plan import RunProfile, plan_jobs
from phaforce_bench.app.runner.report import write_report
from phaforce_bench.app.runner.scheduler import run_jobs

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.long  # a Ray instance and the toy study twice: ~1.5 min


def toy_folder(root, data):
    """A results folder holding the toy study's 2 usb demonstrations (collected once, by smoke_run)."""
    (root / "data").mkdir(parents=True)
    shutil.copy(data, root / "data" / "usb.hdf5")
    (root / "data" / "usb.hdf5.done").touch()
    return root


def trials(root):
    """Each evaluation's rows less the run record (which names its own folder's checkpoint)."""
    return {p.name: [{k: v for k, v in json.loads(line).items() if k != "run"} for line in p.read_text().splitlines()]
            for p in sorted((root / "eval").glob("*.jsonl"))}


def test_the_toy_study_as_ray_tasks_gives_the_local_backends_records_and_tables(tmp_path, smoke_run):
    from phaforce_bench.app.runner import ray_backend

    _, data = smoke_run("rdp", "usb")  # 2 usb demonstrations
    profile = RunProfile("toy", "smoke", tasks=("usb",), methods=("dp",), ablations={}, demos=2, trials=1, workers=2)
    local, remote = toy_folder(tmp_path / "local", data), toy_folder(tmp_path / "ray", data)
    assert not run_jobs(plan_jobs(profile, local), local, 2, log=lambda *a: None)["failed"]
    cluster, cpus, started = ray_backend.start(num_cpus=2)
    try:
        assert started and cpus == 2
        timing = run_jobs(plan_jobs(profile, remote), remote, 2, launch=ray_backend.launcher(cluster),
                          log=lambda *a: None)
    finally:
        cluster.shutdown()
    assert not timing["failed"] and timing["finished"] == ["eval dp on usb", "train dp on usb"]
    assert trials(remote) == trials(local) and len(trials(local)["eval_dp_usb.jsonl"]) == 1
    assert write_report(remote, profile) == write_report(local, profile)
    assert "train" in (remote / "logs" / "train_dp_on_usb.log").read_text()  # the job's output reached its log
