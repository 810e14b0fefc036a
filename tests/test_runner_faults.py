"""A study under faults (issue 21): one runner per folder, no job outlives a runner killed with SIGKILL, and a
folder is what its records say. The runners here are real processes; the study is toy-sized."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from phaforce_bench.app.runner.folder import LOCK_FILE, check_results_folder, held_descriptors, hold_folder
from phaforce_bench.app.runner.plan import RUN_PROFILES, Job, RunProfile, plan_jobs, resolve_profile

ROOT = Path(__file__).resolve().parents[1]
# The toy study of the runner's tests: usb demonstrations -> DP (smoke training) -> 2 usb trials.
TOY = RunProfile("toy", "smoke", tasks=("usb",), methods=("dp",), ablations={}, demos=2, trials=2, workers=1)


def python(code, **kwargs):
    """A Python process running `code` from the checkout (the test's imports and sys.path)."""
    return subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, **kwargs)


def processes():
    """{pid: (state, ppid, session)} of every process now (from /proc/<pid>/stat)."""
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:  # ended while being read
            continue
        out[int(stat.parent.name)] = (fields[0], int(fields[1]), int(fields[3]))
    return out


def session_members(sid):
    """PIDs of the live (not zombie) processes of session `sid` (a job leads its own: scheduler.launch)."""
    return [pid for pid, (state, _, session) in processes().items() if session == sid and state != "Z"]


def children(pid):
    return [child for child, (_, ppid, _) in processes().items() if ppid == pid]


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    pytest.fail(f"{what}: not within {timeout} s")


def test_a_second_holder_of_a_folder_is_refused_with_the_holders_pid_and_start_time(tmp_path):
    with hold_folder(tmp_path, "phaforce-bench run --profile toy"):
        other = python(f"from phaforce_bench.app.runner.folder import hold_folder\n"
                       f"with hold_folder({str(tmp_path)!r}): pass")
        text = other.communicate(timeout=60)[0]
        assert other.returncode == 1 and "another `phaforce-bench run` is writing this folder" in text
        assert f"PID {os.getpid()}" in text and "started 20" in text and "--profile toy" in text
    with hold_folder(tmp_path):  # released when the holder is done
        assert (tmp_path / LOCK_FILE).exists()


def test_the_folder_stays_held_until_the_last_job_that_inherited_the_lock_has_ended(tmp_path):
    """A job inherits the lock's descriptor (scheduler.launch passes held_descriptors()): a runner that has ended
    while its job is still stopping does not yet let a new runner in."""
    flag = tmp_path / "job.started"
    with hold_folder(tmp_path):
        job = subprocess.Popen([sys.executable, "-c", f"import time; open({str(flag)!r}, 'w'); time.sleep(4)"],
                               pass_fds=held_descriptors())
        wait_for(flag.exists, 30, "the job started")
    with pytest.raises(ValueError, match="is writing this folder"):  # the job holds it
        with hold_folder(tmp_path):
            pass
    job.wait(timeout=30)
    with hold_folder(tmp_path):
        pass


def test_a_job_ends_with_its_process_group_when_its_runner_is_killed_with_sigkill(tmp_path):
    """The runner's job (a collection with two episode workers: grandchildren of the runner) watches the runner;
    kill -9 of the runner leaves nothing of the job running (the job's session empties)."""
    data = tmp_path / "usb.hdf5"
    runner = python("import sys\n"
                    "from pathlib import Path\n"
                    "from phaforce_bench.app.runner.plan import Job\n"
                    "from phaforce_bench.app.runner.scheduler import run_jobs\n"
                    f"job = Job('collect', 'collect usb', ['collect', '--task', 'usb', '--episodes', '40', "
                    f"'--workers', '2', '--out', {str(data)!r}], done=Path({str(data)!r} + '.done'), slots=2)\n"
                    f"run_jobs([job], {str(tmp_path)!r}, workers=2, log=lambda *a: None)\n")
    try:
        job = wait_for(lambda: children(runner.pid), 60, "the runner started its job")[0]
        wait_for(lambda: len(session_members(job)) >= 3, 120, "the job started its two episode workers")
    finally:
        runner.kill()  # SIGKILL: the runner can stop nothing
        runner.wait()
    wait_for(lambda: not session_members(job), 30, "every process of the killed runner's job ended")
    assert not data.with_name("usb.hdf5.done").exists()


def toy_runner(out):
    """`phaforce-bench run --profile toy --out <out>` in a process of its own (the toy profile registered first)."""
    return python("import sys\n"
                  "from phaforce_bench.app.runner import plan\n"
                  f"plan.RUN_PROFILES['toy'] = plan.RunProfile('toy', 'smoke', tasks=('usb',), methods=('dp',), "
                  f"ablations={{}}, demos=2, trials=2, workers=1)\n"
                  "from phaforce_bench.app.cli import main\n"
                  f"sys.exit(main(['run', '--profile', 'toy', '--out', {str(out)!r}]))\n",
                  start_new_session=True)


@pytest.mark.long
def test_two_runners_on_one_folder_and_a_runner_killed_during_its_evaluation(tmp_path, monkeypatch, capsys):
    """The real CLI runner on a toy study, twice at once: one straight, into which a second runner is refused; the
    other killed with SIGKILL while its evaluation runs, which leaves no job behind, and rerun at once to the same
    tables as the straight one. ~3 min on 2 cores."""
    from phaforce_bench.app.cli import main

    monkeypatch.setitem(RUN_PROFILES, "toy", TOY)
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    a, b = toy_runner(straight), toy_runner(killed)
    try:
        wait_for((straight / LOCK_FILE).exists, 60, "the first runner holds its folder")
        assert main(["run", "--profile", "toy", "--out", str(straight)]) == 2  # the second runner is refused
        assert f"is writing this folder (PID {a.pid} " in capsys.readouterr().err
        eval_log = killed / "logs" / "eval_dp_on_usb.log"
        wait_for(eval_log.exists, 400, "the evaluation of the runner to kill started")
        job = wait_for(lambda: children(b.pid), 30, "the evaluation job runs")[0]
        time.sleep(3)  # into the first trial
    finally:
        b.kill()
        b.wait()
    wait_for(lambda: not session_members(job), 30, "the killed runner's evaluation ended")
    assert not (killed / "eval" / "eval_dp_usb.summary.json").exists()
    assert main(["run", "--profile", "toy", "--out", str(killed)]) == 0  # the rerun, at once: the folder is free
    session = json.loads((killed / "run.json").read_text())["sessions"][-1]
    assert (session["jobs_skipped"], session["jobs_run"]) == (2, 1)  # collect and train were not done again
    text = a.communicate(timeout=600)[0]
    assert a.returncode == 0, text
    assert "is writing this folder" not in text
    for name in ("main.md", "main.csv"):
        assert (killed / "tables" / name).read_text() == (straight / "tables" / name).read_text()
    assert list((straight / "eval").glob("*.jsonl"))
    for path in (straight / "eval").glob("*.jsonl"):
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        again = [json.loads(x) for x in (killed / "eval" / path.name).read_text().splitlines()]
        assert [(r["seed"], r["success"], r["metrics"]) for r in rows] == \
            [(r["seed"], r["success"], r["metrics"]) for r in again]


# ---------------------------------------------------------------- a folder is what its records say
def summary(path, profile="quick", trials=2, seed=1000, task="charger", method="dp"):
    """An evaluation's summary and its trials, as eval writes them (the fields the folder check reads)."""
    from phaforce_bench.core.executor import EXECUTOR_VERSION
    from phaforce_bench.core.registry import get_task

    run = {"method": method, "task": task, "task_version": get_task(task).version, "executor_version": EXECUTOR_VERSION,
           "profile": profile, "obs_mode": "state"}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"run": run, "results": {"trials": trials, "successes": 0}}))
    path.with_name(path.name.replace(".summary.json", ".jsonl")).write_text(
        "".join(json.dumps({"seed": seed + i, "success": False, "run": run}) + "\n" for i in range(trials)))


def test_a_folder_without_run_json_is_judged_by_its_records_and_never_stamped_as_another_study(tmp_path):
    from phaforce_bench.app.cli import main

    summary(tmp_path / "eval" / "eval_dp_charger.summary.json", profile="quick", trials=2)
    cpu = resolve_profile("cpu", tasks=["charger"], methods=["dp"])
    with pytest.raises(ValueError, match=r"eval_dp_charger.summary.json: run.profile 'quick', this run's plan has "
                                         r"'cpu': the folder holds another study"):
        check_results_folder(tmp_path, cpu, plan_jobs(cpu, tmp_path))
    assert main(["run", "--profile", "cpu", "--tasks", "charger", "--methods", "dp", "--out", str(tmp_path)]) == 2
    assert not (tmp_path / "run.json").exists()  # not stamped
    quick = resolve_profile("quick", tasks=["charger"], methods=["dp"], trials=20)
    with pytest.raises(ValueError, match=r"results.trials 2, this run's plan has 20"):
        check_results_folder(tmp_path, quick, plan_jobs(quick, tmp_path))
    summary(tmp_path / "eval" / "eval_dp_charger.summary.json", profile="quick", trials=20, seed=7)
    with pytest.raises(ValueError, match=r"eval_dp_charger.jsonl: first trial's seed 7, this run's plan has 1000"):
        check_results_folder(tmp_path, quick, plan_jobs(quick, tmp_path))
    summary(tmp_path / "eval" / "eval_dp_charger.summary.json", profile="quick", trials=20)
    check_results_folder(tmp_path, quick, plan_jobs(quick, tmp_path))  # the plan's own evaluation: accepted


def test_a_dataset_or_a_training_of_another_study_is_refused_before_its_job_is_skipped(tmp_path, smoke_run):
    run, data = smoke_run("rdp", "usb")  # 2 demonstrations from seed 0; a smoke-profile training
    profile = resolve_profile("cpu", tasks=["usb"], methods=["rdp"])
    (tmp_path / "data").mkdir()
    shutil.copy(data, tmp_path / "data" / "usb.hdf5")
    (tmp_path / "data" / "usb.hdf5.done").touch()
    with pytest.raises(ValueError, match=r"usb.hdf5: demonstrations 2, this run's plan has 80"):
        check_results_folder(tmp_path, profile, plan_jobs(profile, tmp_path))
    check_results_folder(tmp_path, profile, plan_jobs(profile, tmp_path)[1:])  # that job alone: the rest is empty
    two = RunProfile("two", "cpu", tasks=("usb",), methods=("rdp",), ablations={}, demos=2)
    check_results_folder(tmp_path, two, plan_jobs(two, tmp_path))  # a plan of 2 demonstrations takes it
    shutil.copytree(run, tmp_path / "runs" / "rdp_usb")
    (tmp_path / "runs" / "rdp_usb" / "done").touch()
    with pytest.raises(ValueError, match=r"rdp_usb/config.json: \w+ = .*, this run's plan has"):
        check_results_folder(tmp_path, two, plan_jobs(two, tmp_path))


def test_a_run_with_a_failed_job_reports_every_job_and_exits_non_zero(tmp_path, monkeypatch):
    from phaforce_bench.app.cli import main
    from phaforce_bench.app.runner import scheduler

    def failing(job, logfile):
        return subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"], stdout=logfile, stderr=subprocess.STDOUT)

    real = scheduler.run_jobs
    monkeypatch.setattr(scheduler, "run_jobs", lambda *a, **k: real(*a, launch=failing, **k))
    monkeypatch.setitem(RUN_PROFILES, "toy", TOY)
    with pytest.raises(SystemExit) as exit_:
        main(["run", "--profile", "toy", "--out", str(tmp_path)])
    text = str(exit_.value.code)
    assert text.startswith("phaforce-bench run: 3 jobs did not finish") and "collect usb: exit status 3" in text
    assert "eval dp on usb: not run: it needs 'train dp on usb', which failed" in text
    assert json.loads((tmp_path / "run.json").read_text())["sessions"][-1]["failed"]  # recorded too


@pytest.mark.parametrize("name", ["quick", "cpu"])
def test_the_committed_results_folder_is_one_this_code_continues(name):
    """`phaforce-bench run --profile P` on a fresh clone writes the committed results/P (README): every record
    there must be of this code's task and executor versions and of the profile, or the README's command is
    refused before it starts (as results/quick was after executor version 3, until it was run again)."""
    out = ROOT / "results" / name
    assert (out / "run.json").exists(), f"{out}: the README's committed run is missing"
    profile = resolve_profile(name)
    check_results_folder(out, profile, plan_jobs(profile, out))
