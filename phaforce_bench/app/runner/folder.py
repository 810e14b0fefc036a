"""A results folder as a run finds it: who holds it, and whether what it holds is the plan's.

    with hold_folder(out):                    # one runner per folder, or a ValueError naming the holder
        check_results_folder(out, profile, jobs)   # the folder's records agree with the plan, or a ValueError

One runner per folder. `hold_folder` takes an OS lock (flock) on out/.run.lock. The kernel releases it when the
last process holding the descriptor ends, and every job the runner starts inherits the descriptor
(scheduler.launch), so the folder stays held until the runner and all its jobs are gone: a second runner, or an
immediate rerun after a `kill -9` while a job is still stopping, is refused rather than run beside it. The
lock file names the holder (PID, start time, command) for the refusal's message. It is left in place, since
deleting it would let a third runner lock a new file while the second still holds the old one.

A folder is what its records say. Before the runner skips a job because its output exists, that output must be
what the plan would make: a dataset of the profile's demonstrations (count, seed, observation mode), a training
run of the profile's resolved config, an evaluation of the profile's trials and seeds with the checkpoint's
training profile, under this code's task and executor versions. A folder without run.json is judged the same
way. A folder holding another study is refused, never stamped as this one.
"""

import contextlib
import datetime
import fcntl
import json
import os
import socket
from pathlib import Path

from phaforce_bench.reporting.summary import RESULTS, RUN, SUMMARY_GLOB, RecordError, read_summary, trials_path
from phaforce_bench.core.versions import comparable_versions
from phaforce_bench.lib.version import recorded_version

LOCK_FILE = ".run.lock"
# What the results of a folder depend on: a rerun into it must agree on these (tasks, methods and workers may
# differ: narrowing a run adds to or reuses the same folder).
PROFILE_KEYS = ("policy_profile", "demos", "trials", "demo_seed", "eval_seed", "obs_mode")
_HELD = []  # descriptors of the folder locks this process holds: every job inherits them (scheduler.launch)


def held_descriptors():
    """The descriptors of the folder locks held by this process, for the jobs it starts to inherit."""
    return tuple(_HELD)


@contextlib.contextmanager
def hold_folder(out, command=""):
    """Hold `out` (created if needed) for this runner while the block runs; ValueError if another holds it."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)  # the umask applies, as to every other output
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _holder(fd)
        os.close(fd)
        raise ValueError(f"{out}: another `phaforce-bench run` is writing this folder ({holder}; lock {path}): "
                         f"wait for it to finish, or stop it and run again (it resumes)") from None
    os.ftruncate(fd, 0)
    os.write(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "command": command,
                             "started": datetime.datetime.now().isoformat(timespec="seconds")}).encode())
    _HELD.append(fd)
    try:
        yield path
    finally:
        _HELD.remove(fd)
        os.close(fd)  # the lock ends with the last of its jobs, which hold a copy of the descriptor


def _holder(fd):
    """The lock holder's record, in words; whether that runner still lives (if not, one of its jobs is ending)."""
    try:
        record = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        pid = int(record["pid"])
    except (OSError, ValueError, KeyError, TypeError):
        return "its record is unreadable"
    try:
        os.kill(pid, 0)
        alive = True
    except ProcessLookupError:
        alive = False
    except PermissionError:  # another user's process: it exists
        alive = True
    text = f"PID {pid} on {record.get('host', '?')}, started {record.get('started', '?')}: {record.get('command', '')}"
    if not alive:
        text += "; that runner has ended and a job it started is still stopping: retry in a few seconds"
    return text


def _option(job, name):
    return job.argv[job.argv.index(name) + 1]


def _refuse(path, what, recorded, planned):
    raise ValueError(f"{path}: {what} {recorded!r}, this run's plan has {planned!r}: the folder holds another study; "
                     f"use another --out (or move the file aside to redo that job)")


def check_results_folder(out, profile, jobs=()):
    """Refuse to continue a results folder whose finished work another profile or another version of the tasks or
    the executor wrote: its jobs would be skipped as done and their numbers mixed with this run's. `jobs`: the
    plan (phaforce_bench.app.runner.plan.Job); each one whose output exists is checked against its command."""
    out = Path(out)
    path = out / "run.json"
    if path.exists():
        try:
            recorded = json.loads(path.read_text())["profile"]
            if not isinstance(recorded, dict):
                raise TypeError(f"its profile is {recorded!r}, not an object")
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as e:
            raise ValueError(f"{path}: not a readable run record ({e}); move the folder aside or use another --out") \
                from None
        for key in PROFILE_KEYS:
            if key in recorded and recorded[key] != getattr(profile, key):
                raise ValueError(f"{out}: written with {key} = {recorded[key]!r} (profile {recorded.get('name')!r}), "
                                 f"this run has {getattr(profile, key)!r}: use another --out")
    done = [job for job in jobs if job.done.exists() and job.kind in _JOB_CHECKS]
    planned = {job.done for job in done if job.kind in ("eval", "video")}  # checked in full below
    for summary in (sorted(out.glob(f"eval/{SUMMARY_GLOB}")) + sorted(out.glob(f"sweeps/*/{SUMMARY_GLOB}"))
                    + sorted(out.glob(f"videos/{SUMMARY_GLOB}"))):
        if summary not in planned:  # another plan's evaluation in the folder: its versions and profile
            _check_evaluation(summary, profile)
    for job in done:
        _JOB_CHECKS[job.kind](job, profile)


def _check_evaluation(summary, profile, trials=None, seed=None):
    """An evaluation's summary: readable, of this code's task and executor versions, of a policy trained with the
    profile's training profile and observations; and of `trials` trials from `seed` where given."""
    from phaforce_bench.core.executor import EXECUTOR_VERSION
    from phaforce_bench.core.registry import get_task

    try:
        run, results = read_summary(summary)
    except RecordError as e:
        raise ValueError(f"{e}; delete it to evaluate again") from None
    if "task_version" not in run:  # before records carried it: nothing says which task it evaluated
        raise ValueError(f"{summary}: no task_version in its run record: its trials are not comparable with new "
                         f"ones; move {summary.parent.parent} aside or use another --out")
    for key, now in (("task_version", get_task(run["task"]).version), ("executor_version", EXECUTOR_VERSION)):
        if str(now) not in comparable_versions(run, key):
            raise ValueError(f"{summary}: evaluated with {key} {recorded_version(run, key)}, this code has {now}: "
                             f"its trials are not comparable with new ones; move {summary.parent.parent} aside or "
                             f"use another --out")
    for key, planned in (("profile", profile.policy_profile), ("obs_mode", profile.obs_mode)):
        if key in run and run[key] != planned:
            _refuse(summary, f"{RUN}.{key}", run[key], planned)
    if trials is not None and results["trials"] != trials:
        _refuse(summary, f"{RESULTS}.trials", results["trials"], trials)
    if seed is not None:
        first = _first_seed(trials_path(summary))
        if first != seed:
            _refuse(trials_path(summary), "first trial's seed", first, seed)


def _first_seed(jsonl):
    try:
        with open(jsonl) as f:
            return json.loads(f.readline()).get("seed")
    except (OSError, ValueError, AttributeError):
        return None  # no readable first trial: not the plan's evaluation


def _check_eval_job(job, profile):
    _check_evaluation(job.done, profile, int(_option(job, "--trials")), int(_option(job, "--seed")))


def _check_collect_job(job, profile):
    from phaforce_bench.core.dataset import DatasetError, demo_keys, read_metadata

    import h5py

    data = Path(_option(job, "--out"))
    try:
        meta = read_metadata(data)
        with h5py.File(data, "r") as f:
            demos = len(demo_keys(f))
    except (OSError, DatasetError, KeyError) as e:
        raise ValueError(f"{data}: not a readable dataset ({e}); move it aside to collect again") from None
    for what, recorded, planned in (("task", meta.get("task"), _option(job, "--task")),
                                    ("observation mode", meta.get("obs_mode"), _option(job, "--obs")),
                                    ("first seed", meta.get("seed"), int(_option(job, "--seed"))),
                                    ("demonstrations", demos, int(_option(job, "--episodes")))):
        if recorded != planned:
            _refuse(data, what, recorded, planned)


def _check_train_job(job, profile):
    from phaforce_bench.app.train import resolved_config

    run = Path(_option(job, "--out"))
    path = run / "config.json"
    try:
        recorded = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not a readable training config ({e}); move {run} aside to train again") from None
    if not isinstance(recorded, dict):
        _refuse(path, "a config", recorded, "an object")
    overrides = {"obs_mode": _option(job, "--obs")}
    if "--seed" in job.argv:  # a training seed other than the profile's
        overrides["seed"] = int(_option(job, "--seed"))
    config = resolved_config(job.method, _option(job, "--profile"), overrides, task=_option(job, "--task"))
    planned = json.loads(json.dumps(config.to_dict()))
    # a field added later (PolicyConfig.recipe_dict), missing from a config recorded before it: its default then
    recorded = {**{k: planned[k] for k in planned if k not in config.recipe_dict()}, **recorded}
    differ = sorted(k for k in set(planned) | set(recorded) if recorded.get(k) != planned.get(k))  # lists as JSON's
    if differ:
        _refuse(path, f"{differ[0]} =", recorded.get(differ[0]), planned.get(differ[0]))


_JOB_CHECKS = {"collect": _check_collect_job, "train": _check_train_job, "eval": _check_eval_job,
               "video": _check_eval_job}
