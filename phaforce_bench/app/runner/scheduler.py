"""Runs a plan's jobs as `phaforce-bench` subprocesses, `workers` at a time, each with one torch thread.

One thread per job: two processes that each spin two OpenMP threads on two cores slow each other by tens of
times. A job starts when the jobs it needs have finished; a job whose `done` file exists is skipped (its command
would find its work done) unless a job it needs runs again; a failed job is reported with its log and the jobs
that need it are skipped, the rest go on. An evaluation that would leave slots idle (nothing else ready to start)
takes them as `eval --workers`, whose records do not depend on the worker count. Each job's output goes to out/logs/<job>.log (appended: a resumed run keeps the earlier attempts).
Each job runs in its own process group (its own session), which the runner ends when it stops (Ctrl-C, SIGTERM,
an error). A runner killed with SIGKILL cannot stop anything, so each job watches it (`watch_runner`, run by the
CLI in every job) and ends its own process group once the runner is gone: no orphan goes on writing into the
folder. Jobs inherit the folder's lock (folder.hold_folder), which therefore ends only with the last of them.
Their commands write whole files only (write, then rename), so the rerun continues from what they left.
"""

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

POLL_S = 0.5
# Rough durations (s) of a job of each kind where neither this machine's records nor a calibration (rates.py) give
# one: the last resort of the first ETA.
FIRST_GUESS_S = {"collect": 150.0, "train": 1200.0, "derive": 20.0, "eval": 400.0, "plot": 60.0,
                 "video": 120.0}


RUNNER_PID = "PHAFORCE_BENCH_RUNNER_PID"  # set in a job's environment: the runner it watches (watch_runner)


def job_settings():
    """What every job's environment sets, whichever backend starts it: one thread, and headless rendering."""
    return {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def job_env():
    env = {**os.environ, **job_settings()}
    env[RUNNER_PID] = str(os.getpid())
    return env


def watch_runner(poll_s=0.5):
    """In a job the runner started (RUNNER_PID set, the runner its parent, the job leading its own process group):
    once the runner is gone (this process's parent changes, as a `kill -9` of the runner leaves it to init), end
    this job's process group, its own workers included, with SIGKILL, as the runner got: every command leaves whole
    files only. A daemon thread; nothing happens in any other process."""
    pid = os.environ.pop(RUNNER_PID, None)  # popped: the processes this job starts are not the runner's jobs
    if not pid or not pid.isdigit() or os.getpgrp() != os.getpid():
        return
    if os.getppid() != int(pid):  # the runner died before this job got here (a start slowed by a loaded machine)
        os.killpg(os.getpgrp(), signal.SIGKILL)

    def watch():
        while os.getppid() == int(pid):
            time.sleep(poll_s)
        os.killpg(os.getpgrp(), signal.SIGKILL)

    threading.Thread(target=watch, name="watch-runner", daemon=True).start()


def stop(proc):
    """End a job the runner started: its whole process group (collect's episode workers too) where it leads one
    (launch starts each job in its own session), else the process; then wait for it. Another backend's handle
    (ray_backend.RayJob) ends its job itself."""
    if not isinstance(proc, subprocess.Popen):
        proc.stop()
        return
    try:
        if os.getpgid(proc.pid) == proc.pid:
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            proc.terminate()
    except ProcessLookupError:  # already ended
        pass
    proc.wait()


def command(argv):
    """A job's command from its argv: `python -m phaforce_bench ...`, or a `-m module ...` job as given, with this
    process's Python (in a Ray worker: the node's own)."""
    args = list(argv)
    return [sys.executable] + (args if args[0] == "-m" else ["-m", "phaforce_bench"] + args)


def launch(job, logfile):
    """Start `job` as a subprocess writing to `logfile`, with one torch thread (job_env): the runner's launcher, which
    tests wrap. Its environment matters for reproducibility: a training with two threads sums in another order and
    ends with other weights, so a run resumed with a different thread count would not match a straight one. The job
    leads its own session (a terminal's Ctrl-C reaches the runner, which stops its jobs) and inherits the folder
    locks the runner holds."""
    from phaforce_bench.app.runner.folder import held_descriptors

    return subprocess.Popen(command(job.argv), stdout=logfile, stderr=subprocess.STDOUT, env=job_env(),
                            start_new_session=True, pass_fds=held_descriptors())


def _log_path(out, job):
    return Path(out) / "logs" / (job.name.replace(" ", "_") + ".log")


def _fmt(seconds):
    seconds = int(max(seconds, 0))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Stage, job and an ETA. A job's estimate (rates.py says where each figure comes from) is its size (Job.work)
    times the mean seconds per unit of the finished jobs of its kind and method on this machine (a PhaForce training
    sample costs more than a DP one), else the calibration's estimate of the job (`calibrated`: job name ->
    seconds, rates.calibrate), else the rate of the nearest timed base class's method, else of its kind, else a
    first guess; `history` (job name -> seconds, the jobs earlier sessions of the same run finished on this
    machine: report.recorded_durations) counts as finished, so a resumed run's first ETA comes from this machine's
    durations. The ETA is the end of the plan's schedule as the scheduler would run it with those estimates
    (`schedule_end`): the jobs in order, each once its needs have ended and its slots are free."""

    def __init__(self, jobs, workers, log, history=None, known=(), calibrated=None):
        self.workers, self.log = workers, log
        self.calibrated = dict(calibrated or {})
        self.seen = {}  # (kind, method) -> [seconds per unit of work]
        by_name = {j.name: j for j in (*known, *jobs)}  # known: jobs of the history outside this plan (other tasks)
        for name, seconds in (history or {}).items():
            if name in by_name:
                self.add(by_name[name], seconds)

    def add(self, job, seconds):
        self.seen.setdefault((job.kind, job.method), []).append(seconds / job.work)

    def timed(self, job):
        """Whether this machine has timed a job of `job`'s kind and method (no calibration needed for it)."""
        return bool(self.seen.get((job.kind, job.method)))

    def estimate(self, job):
        rates = self.seen.get((job.kind, job.method))
        if not rates and job.name in self.calibrated:
            return self.calibrated[job.name]
        rates = (rates or self._rates_of_a_base(job)
                 or [r for (kind, _), rs in self.seen.items() if kind == job.kind for r in rs])
        return job.work * sum(rates) / len(rates) if rates else FIRST_GUESS_S.get(job.kind, 60.0)

    def _rates_of_a_base(self, job):
        """The rates of the nearest method whose policy class `job.method`'s derives from (w/o PB: PhaForce's; DP
        force-concat: DP's), for a method not yet timed; [] if none is, or the method is not registered."""
        from phaforce_bench.core.registry import method_class

        timed = {}
        for kind, method in self.seen:
            if kind == job.kind and method:
                try:
                    timed.setdefault(method_class(method), method)
                except ValueError:
                    continue
        try:
            bases = method_class(job.method).__mro__[1:] if job.method else ()
        except ValueError:
            return []
        return next((self.seen[(job.kind, timed[b])] for b in bases if b in timed), [])

    def eta(self, pending, running, now):
        """Seconds until the last of `pending` and `running` ((job, start) pairs) ends: schedule_end with this
        machine's estimates, a running job's less the time it has run."""
        # a widened evaluation (_widened) splits its trials over its slots
        left = {j.name: max(self.estimate(j) / (j.slots if j.kind == "eval" else 1) - (now - start), 0.0)
                for j, start in running}
        return schedule_end([j for j, _ in running], left, pending, self.estimate, self.workers)

    def event(self, what, job, done, total, pending, running, now):
        self.log(f"[{job.kind}] {job.name}: {what} ({done}/{total} jobs done, {len(running)} running; "
                 f"ETA {_fmt(self.eta(pending, running, now))})")


def schedule_end(running, left, pending, estimate, workers):
    """When the scheduler (run_jobs) would end `pending` after `running` (left: name -> seconds each has left),
    each job taking estimate(job) seconds: the jobs started in list order as their needs end and their slots free
    up, an evaluation that would leave slots idle widened over them (_widened: its trials split over the workers,
    so its time divided). Needs outside these jobs count as ended; a job whose needs can never end (a cycle, a
    job needing one of more slots than there are) adds its time spread over the workers."""
    clock, active, order = 0.0, {}, list(pending)  # name -> (end time, slots)
    for job in running:
        active[job.name] = (left.get(job.name, 0.0), job.slots)
    waiting = {j.name for j in order} | set(active)
    while order:
        used = sum(slots for _, slots in active.values())
        for job in list(order):
            if any(n in waiting for n in job.needs):
                continue
            if used + min(job.slots, workers) > workers:
                continue
            order.remove(job)
            seconds, widened = estimate(job), _widened(job, workers - used, order, lambda n: n not in waiting)
            slots = min(job.slots, workers) if widened is job else widened.slots
            active[job.name] = (clock + (seconds if widened is job else seconds / slots), slots)
            used += slots
        if not active:  # nothing runs and nothing can start: what is left cannot be scheduled
            return clock + sum(estimate(j) for j in order) / max(1, workers)
        name, (end, _) = min(active.items(), key=lambda item: item[1][0])
        clock = max(clock, end)
        del active[name]
        waiting.discard(name)
    return max([clock] + [end for end, _ in active.values()])


def up_to_date(jobs, keep_evaluations=False):
    """Names of the jobs a run skips: its output exists and so do those of everything it needs (make's rule: a job
    whose prerequisite runs again, e.g. a training of a fresh clone beside committed evaluations, runs again too).
    keep_evaluations: an evaluation (any job nothing else needs: eval, video, plot) whose output exists is kept
    even where its policy is gone, and a job runs only if a missing evaluation needs it: a study continued on a
    machine that kept the records but not the checkpoints trains only what it has not evaluated.
    `jobs` in dependency order."""
    skipped = set()
    for job in jobs:
        if job.done.exists() and all(n in skipped for n in job.needs):
            skipped.add(job.name)
    if not keep_evaluations:
        return skipped
    by_name = {j.name: j for j in jobs}
    needed = {n for j in jobs for n in j.needs}
    run = {j.name for j in jobs if j.name not in needed and not j.done.exists()}
    todo = list(run)
    while todo:
        for name in by_name[todo.pop()].needs:
            if name not in run and name not in skipped:
                run.add(name)
                todo.append(name)
    return set(by_name) - run


def plan_text(jobs, history=None, workers=2, keep_evaluations=False, known=(), calibrated=None):
    """What a run would do, without doing it: each job, whether it is done or would run and its estimate (the
    ETA's), and the total. known, calibrated: Progress's."""
    skipped = up_to_date(jobs, keep_evaluations)
    progress = Progress(jobs, workers, log=None, history=history, known=known, calibrated=calibrated)
    todo = [j for j in jobs if j.name not in skipped]
    lines = [f"{'done' if j.name in skipped else 'to run':7s} {j.name}"
             + ("" if j.name in skipped else f"  (~{_fmt(progress.estimate(j))})") for j in jobs]
    lines.append(f"{len(skipped)} of {len(jobs)} jobs done, {len(todo)} to run: ETA "
                 f"{_fmt(progress.eta(todo, [], 0.0))} at {workers} at a time")
    return "\n".join(lines)


def _widened(job, free, pending, ended):
    """An evaluation that would leave slots idle (nothing else can start now) takes them all, as `eval --workers`:
    its records are the same for any number of workers (tested), so only its duration changes. ended(name): whether
    the job of that name has ended (the run's, and the ETA's schedule_end)."""
    if job.kind != "eval" or free < 2 or "--workers" in job.argv:
        return job
    if any(all(ended(n) for n in other.needs) for other in pending):
        return job
    return replace(job, argv=[*job.argv, "--workers", str(free)], slots=free)


def run_jobs(jobs, out, workers=2, log=print, launch=launch, on_change=None, history=None, keep_evaluations=False,
             known=(), calibrated=None):
    """Run `jobs` (phaforce_bench.app.runner.plan.Job, in dependency order); returns {"finished", "skipped", "failed"
    (name -> reason), "durations" (name -> s), "interrupted" (name -> s a job ran before the run was stopped),
    "wall_s"}. launch(job, logfile) -> Popen (tests replace it);
    on_change(that dict so far) after each job ends and when interrupted, so a record of the run survives a kill; history (job name ->
    s, timed by earlier sessions on this machine) informs the ETA, with `known` the jobs it names outside this plan
    and `calibrated` the calibration's estimates (Progress);
    keep_evaluations: up_to_date's."""
    started_at = time.monotonic()
    names = {j.name for j in jobs}
    if len(names) != len(jobs):  # running jobs are watched by name: a second of one name would go unwatched
        twice = sorted({j.name for j in jobs if sum(k.name == j.name for k in jobs) > 1})
        raise ValueError(f"the plan holds two jobs named {twice}")
    for job in jobs:
        unknown = [n for n in job.needs if n not in names]
        if unknown:
            raise ValueError(f"job {job.name!r} needs {unknown}, which the plan does not hold")
    skipped = up_to_date(jobs, keep_evaluations)
    finished, failed, durations = set(skipped), {}, {}
    pending = [j for j in jobs if j.name not in skipped]
    running = {}  # name -> (job, process, start, logfile)
    progress = Progress(jobs, workers, log, history, known, calibrated)

    def so_far(interrupted=None):
        return {"finished": sorted(finished - skipped), "skipped": sorted(skipped), "failed": dict(failed),
                "durations": dict(durations), "interrupted": dict(interrupted or {}),
                "wall_s": time.monotonic() - started_at}

    if skipped:
        log(f"{len(skipped)} of {len(jobs)} jobs already done (their outputs exist): skipped")
    try:
        while pending or running:
            now = time.monotonic()
            for job in list(pending):
                blocked = [n for n in job.needs if n in failed]
                if blocked:
                    pending.remove(job)
                    failed[job.name] = f"not run: it needs {blocked[0]!r}, which failed"
                    continue
                used = sum(j.slots for j, _, _, _ in running.values())
                if used + min(job.slots, workers) <= workers and all(n in finished for n in job.needs):
                    pending.remove(job)
                    job = _widened(job, workers - used, pending, finished.__contains__)
                    path = _log_path(out, job)
                    path.parent.mkdir(parents=True, exist_ok=True)
                    logfile = path.open("a")
                    running[job.name] = (job, launch(job, logfile), now, logfile)
                    progress.event("started", job, len(finished) - len(skipped), len(jobs) - len(skipped), pending,
                                   [(j, s) for j, _, s, _ in running.values()], now)
            for name, (job, proc, start, logfile) in list(running.items()):
                code = proc.poll()
                if code is None:
                    continue
                logfile.close()
                del running[name]
                durations[name] = time.monotonic() - start
                if code == 0:
                    job.done.parent.mkdir(parents=True, exist_ok=True)
                    job.done.touch()
                    finished.add(name)
                    progress.add(job, durations[name])
                    what = f"done in {_fmt(durations[name])}"
                else:
                    failed[name] = f"exit status {code}; see {_log_path(out, job)}"
                    what = f"FAILED ({failed[name]})"
                progress.event(what, job, len(finished) - len(skipped), len(jobs) - len(skipped), pending,
                               [(j, s) for j, _, s, _ in running.values()], time.monotonic())
                if on_change:
                    on_change(so_far())
            if running:
                time.sleep(POLL_S)
    except BaseException:
        now = time.monotonic()
        cut = {name: now - start for name, (_, _, start, _) in running.items()}  # a resumed job's earlier part
        for job, proc, _, logfile in running.values():  # interrupted: stop the jobs; they left whole files only
            stop(proc)
            logfile.close()
        if on_change:  # the session's record keeps its wall time up to the interruption
            on_change(so_far(cut))
        raise
    return so_far()
