"""`phaforce-bench run`: the study in one command, collect -> train -> evaluate -> the paper's tables.

Resumable: rerun the same command to continue (the runner's plan, phaforce_bench/app/runner/plan.py).
"""

import datetime
import signal
import sys
from pathlib import Path

from phaforce_bench.app.options import COUNT, command_line


def add_arguments(p):
    p.add_argument("--profile", default="quick", help="quick (the first run: charger, DP vs PhaForce and its "
                                                      "sweeps, about a quarter of an hour on 2 cores: --dry-run "
                                                      "estimates it on this machine), cpu (the whole study in state "
                                                      "mode, hours) or paper (image observations, for a GPU)")
    p.add_argument("--tasks", nargs="+", help="only these tasks")
    p.add_argument("--methods", nargs="+", help="only these methods (ablation variants run on their own tasks)")
    p.add_argument("--trials", type=COUNT, help="evaluation trials per method and task (default: the profile's)")
    p.add_argument("--workers", type=COUNT, help="jobs at a time, one thread each (default: the profile's)")
    p.add_argument("--train-seeds", type=COUNT, metavar="N",
                   help="train every method N times (training seeds 0 .. N-1, the data and trial seeds shared) and "
                        "evaluate each; the tables show each cell's mean and range over the seeds (default: the "
                        "profile's: cpu 3 for DP and PhaForce, 1 otherwise)")
    p.add_argument("--out", help="results folder (default results/<profile>)")
    p.add_argument("--sweep", action="append", default=[], metavar="PARAM=V1,V2,...",
                   help="also evaluate the trained policies across a shifted parameter: an environment's (e.g. "
                        "board_raise=0,0.01,0.02,0.03,0.04, socket_offset=-0.004,0,0.004), latency_steps=0,3,6, or "
                        "early_stop=1,0 (protocol v3 against the state at the horizon, the count before v3); "
                        "besides the profile's own sweeps (quick: socket_offset=0,0.003,0.006 and early_stop=1,0), "
                        "replacing the one of the same parameter")
    p.add_argument("--no-profile-sweeps", action="store_true",
                   help="leave out the profile's own sweeps: the trainings and their evaluations only (a folder "
                        "that differs from the committed results/<profile> by the sweep tables)")
    p.add_argument("--keep-evaluations", action="store_true",
                   help="count an evaluation whose records exist as done even where its policy is not on disk, and "
                        "run only what the missing evaluations need (a study continued on a machine, or in a session, "
                        "that kept the records but not the checkpoints); without it a retrained policy is evaluated "
                        "again")
    p.add_argument("--dry-run", action="store_true",
                   help="print the jobs, which are done and which would run with their estimates, and run nothing")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local: the jobs as subprocesses of this machine; ray: each job a Ray task on a cluster "
                        "(the optional extra: pip install -e \".[ray]\"; the results folder on a filesystem every "
                        "node shares)")
    p.add_argument("--address", help="with --backend ray: the cluster to join (auto, HOST:PORT); without it a local "
                                     "Ray instance with --workers CPUs is started")
    p.add_argument("--video", action="store_true",
                   help="also render each evaluation's first trial to <out>/videos/<method>_<task>.mp4 (the three "
                        "cameras, the labelled and believed phase, F_n)")


def main(args):
    from phaforce_bench.app.runner.plan import (evaluations, evaluations_first, plan_jobs, resolve_profile,
                                                run_sweeps, sweep_aliases, sweep_jobs, video_jobs)
    from phaforce_bench.app.runner.folder import check_results_folder, hold_folder
    from phaforce_bench.app.runner.report import record_sweep_aliases, recorded_durations
    from phaforce_bench.app.runner.scheduler import plan_text
    from phaforce_bench.lib.io import check_writable

    from phaforce_bench.app.options import warn_above_cores

    if args.address and args.backend != "ray":
        raise ValueError(f"--address {args.address}: a Ray cluster's address, for --backend ray only")
    profile = resolve_profile(args.profile, args.tasks, args.methods, args.trials, args.workers, args.train_seeds)
    if args.backend == "local":
        warn_above_cores("run", profile.workers, "each job runs slower (and a collection spawns that many episode workers)")
    out = Path(args.out or f"results/{profile.name}")
    jobs, aliases = plan_jobs(profile, out), []
    for param, values in run_sweeps(profile, args.sweep, not args.no_profile_sweeps):  # the same checkpoints,
        jobs += sweep_jobs(profile, out, param, values)  # evaluated across a shifted parameter
        aliases.append((param, sweep_aliases(profile, param, values)))  # points the run evaluates anyway
    if args.video:
        jobs += video_jobs(profile, out)
    jobs = evaluations_first(jobs)
    pairs = evaluations(profile)
    if not pairs:  # e.g. --methods phaforce_wo_fast --tasks drawer: the variant is evaluated on other tasks only
        raise ValueError(f"run --profile {profile.name}: the plan has no evaluation (methods {list(profile.methods)}, "
                         f"tasks {list(profile.tasks)}, ablations on their own tasks {dict(profile.ablations)})")
    # The whole profile's jobs: the ETA reads the folder's earlier durations of other tasks and methods by name
    # (a run narrowed to the wiping tasks estimates them from the plug-in trainings' seconds per sample).
    known = plan_jobs(resolve_profile(args.profile, trials=args.trials, train_seeds=args.train_seeds), out)
    for param, by_value in aliases:
        for value, by_task in sorted(by_value.items()):
            for task, (source, _) in sorted(by_task.items()):
                print(f"sweep {param}={value:g} on {task}: the {source} evaluations of the run, not run again")
    if args.dry_run:
        check_results_folder(out, profile, jobs)
        history = recorded_durations(out, (*known, *jobs))
        print(plan_text(jobs, history, profile.workers, args.keep_evaluations, known,
                        _calibration(profile, jobs, history, known, args.keep_evaluations)))
        return
    check_writable(out / "run.json", "--out")
    command = command_line()
    with hold_folder(out, command):  # one runner per folder; its jobs hold it too, until the last has ended
        check_results_folder(out, profile, jobs)  # what the folder holds is this plan's, before a job is skipped
        for param, by_value in aliases:
            record_sweep_aliases(out, param, by_value)
        _run(args, profile, out, jobs, pairs, command, known)


def _run(args, profile, out, jobs, pairs, command, known):
    """The run itself, in the folder this runner holds."""
    from phaforce_bench.app.runner.report import recorded_durations, update_run_record, write_report
    from phaforce_bench.app.runner.scheduler import run_jobs

    workers, where, stop_ray, backend = profile.workers, "", None, {}  # the local backend: the scheduler's launch
    if args.backend == "ray":
        from phaforce_bench.app.runner import ray_backend

        ray, cpus, started = ray_backend.start(args.address, num_cpus=profile.workers)
        backend = {"launch": ray_backend.launcher(ray)}
        workers = cpus if args.address and args.workers is None else profile.workers  # a cluster: all its CPUs
        where, stop_ray = f" as Ray tasks ({cpus} CPUs)", (ray.shutdown if started else None)
    print(f"phaforce-bench run --profile {profile.name}: {len(pairs)} evaluations ({profile.trials} trials each) of "
          f"{len({m for m, _ in pairs})} methods on {len(profile.tasks)} tasks, {len(jobs)} jobs, {workers} at "
          f"a time{where}; writing {out}")
    session = datetime.datetime.now().isoformat(timespec="seconds")
    history = recorded_durations(out, (*known, *jobs))  # before this session's record joins it: the ETA's durations
    # a Ray cluster's nodes are not this machine: its jobs are estimated from their own times as they finish
    calibrated = {} if args.backend == "ray" else _calibration(profile, jobs, history, known, args.keep_evaluations)

    def record_so_far(timing):  # after every job: a killed run still reports the wall time it spent
        update_run_record(out, profile, command, timing, session)

    # A SIGTERM (the session ending, `kill`) unwinds like Ctrl-C: the scheduler stops its jobs, which leave whole
    # files only, and the same command continues the run.
    previous = signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        timing = run_jobs(jobs, out, workers, on_change=record_so_far, history=history,
                          keep_evaluations=args.keep_evaluations, known=known, calibrated=calibrated, **backend)
    finally:
        signal.signal(signal.SIGTERM, previous)
        if stop_ray:
            stop_ray()
    record = update_run_record(out, profile, command, timing, session)
    text = write_report(out, profile)
    if text:
        print("\n" + text)
    print(f"wall time this session {record['sessions'][-1]['wall_s']:.0f} s, over all sessions "
          f"{record['total_wall_s']:.0f} s; tables in {out / 'tables'}, record in {out / 'run.json'}")
    if timing["failed"]:
        lines = "\n".join(f"  {name}: {why}" for name, why in timing["failed"].items())
        raise SystemExit(f"phaforce-bench run: {len(timing['failed'])} jobs did not finish:\n{lines}")


def _calibration(profile, jobs, history, known, keep_evaluations):
    """The calibration's estimates (rates.calibrate) of the jobs to run whose kind and method this machine's records
    in the folder have not timed; {} where they all are."""
    from phaforce_bench.app.runner.rates import calibrate
    from phaforce_bench.app.runner.scheduler import Progress, up_to_date

    skipped = up_to_date(jobs, keep_evaluations)
    progress = Progress(jobs, profile.workers, log=None, history=history, known=known)
    untimed = [j for j in jobs if j.name not in skipped and not progress.timed(j)]
    if not untimed:
        return {}
    print(f"calibrating: {len(untimed)} jobs to estimate, of kinds and methods the folder holds no record of from "
          f"this machine")
    return calibrate(untimed, profile.policy_profile, profile.obs_mode, profile.train_device)
