"""The `phaforce-bench` command line.

    phaforce-bench tasks     [NAME ...]
    phaforce-bench methods
    phaforce-bench collect   --task usb --episodes 80 --out data/usb.hdf5 [--obs state|image] [--seed S] [--workers N]
    phaforce-bench train     --method dp|dp_force --task usb --data data/usb.hdf5 --profile cpu --out runs/dp_usb [--resume]
    phaforce-bench eval      --checkpoint runs/dp_usb/policy.pt --task usb --trials 20 --seed 0 [--video out.gif]
    phaforce-bench validity  [--episodes 20] [--seed 1000] [--tasks ...] [--out results/task_validity.json]
    phaforce-bench perf      [--out results/perf.json]
    phaforce-bench snapshot  [--out docs/images] [--size 256] [--env ContactRichEnv]

Tasks and methods are found by name through the registry (entry points, phaforce_bench/registry.py).
Bad values exit with status 2 and a message naming the option. Later issues add run.
"""

import argparse
import datetime
import importlib
import json
import os
import shlex
import signal
import sys
from pathlib import Path


def _cmd_perf(args):
    from phaforce_bench.io import atomic_write_json, check_writable
    from phaforce_bench.perf import format_perf, run_perf

    if args.out:
        check_writable(args.out, "--out")

    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    if args.plan:
        from phaforce_bench.perf import format_plan_latency, run_plan_latency

        methods = tuple(args.methods or ("dp", "dp_force"))
        record = _record(args, run_plan_latency(methods))  # threads set above
        table = format_plan_latency(record["results"], methods)
    elif args.corrector:
        from phaforce_bench.perf import format_corrector_latency, run_corrector_latency

        methods = tuple(args.methods or ("phaforce",))
        record = _record(args, run_corrector_latency(methods))
        table = format_corrector_latency(record["results"], methods)
    elif args.train:
        from phaforce_bench.perf import format_train_throughput, run_train_throughput

        if not (args.state_data and args.image_data):
            raise SystemExit("perf --train needs --state-data and --image-data (datasets from phaforce-bench collect)")
        record = _record(args, run_train_throughput(args.state_data, args.image_data))
        table = format_train_throughput(record["results"])
    else:
        record = _record(args, run_perf(physics_steps=args.physics_steps, camera_steps=args.camera_steps, size=args.size))
        table = format_perf(record["results"])
    print(f"{record['date']} | {record['machine']}\n`{record['command']}`\n")
    print(table)
    if args.out:
        atomic_write_json(args.out, record)
        print(f"\nwrote {args.out}")


def _record(args, results):
    from phaforce_bench.machine import machine_description

    return {
        "date": datetime.date.today().isoformat(),
        "command": "phaforce-bench " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
        "machine": machine_description(),
        "results": results,
    }


def _cmd_validity(args):
    from phaforce_bench.io import atomic_write_json, check_writable
    from phaforce_bench.registry import get_task, task_names
    from phaforce_bench.validity import format_validity, run_validity

    if args.out:
        check_writable(args.out, "--out")
    tasks = args.tasks or task_names()
    for name in tasks:
        get_task(name)  # an unknown name fails here, listing the known ones, before any episode runs
    seeds = list(range(args.seed, args.seed + args.episodes))
    record = _record(args, run_validity(tasks, seeds, log=lambda m: print(m, file=sys.stderr)))
    print(f"{record['date']} | {record['machine']}\n`{record['command']}`\n")
    print(format_validity(record["results"]))
    if args.out:
        atomic_write_json(args.out, record)
        print(f"\nwrote {args.out}")


def _cmd_train(args):
    from phaforce_bench.io import check_writable
    from phaforce_bench.train import train_method

    check_writable(Path(args.out) / "policy.pt", "--out")
    _run_imports(args)
    overrides = {k: v for k, v in (("train_steps", args.steps), ("obs_mode", args.obs)) if v is not None}
    overrides.update(dict(args.set))
    resume = args.resume or (args.resume_if_present and (Path(args.out) / "train_state.pt").exists())
    _, summary = train_method(args.method, args.data, args.out, task=args.task, profile=args.profile,
                              overrides=overrides, resume=resume)
    print(json.dumps(summary))


def _cmd_eval(args):
    from phaforce_bench.evaluate import evaluate, summary_path
    from phaforce_bench.executor import ExecutorConfig
    from phaforce_bench.io import check_writable
    from phaforce_bench.policy import load_policy
    from phaforce_bench.registry import get_task

    _run_imports(args)
    spec = get_task(args.task)
    jsonl = args.out or str(Path(args.checkpoint).with_name(f"eval_{spec.name}_seed{args.seed}.jsonl"))
    check_writable(jsonl, "--out")
    policy, meta = load_policy(args.checkpoint, task=spec)  # refuses a task with other phases
    if args.inference_steps is not None:
        policy.set_inference_steps(args.inference_steps)
    header = {k: v for k, v in _record(args, None).items() if k != "results"}
    evaluate(policy, spec, trials=args.trials, seed=args.seed, jsonl=jsonl, video=args.video,
             executor_config=ExecutorConfig(latency_steps=args.latency), checkpoint=args.checkpoint, meta=meta,
             header=header, resume=args.resume, env_overrides=dict(args.env))
    print(f"wrote {jsonl} and {summary_path(jsonl)}")


def _cmd_plot(args):
    from phaforce_bench.io import check_writable
    from phaforce_bench.plots import episode_traces, plot_episode
    from phaforce_bench.policy import load_policy
    from phaforce_bench.registry import get_task

    _run_imports(args)
    check_writable(args.out, "--out")
    spec = get_task(args.task)
    policy, _ = load_policy(args.checkpoint, task=spec)
    traces = episode_traces(policy, spec, args.seed)
    plot_episode(traces, spec, args.out, title=f"{policy.name} on {spec.name}, seed {args.seed}:")
    print(f"wrote {args.out}")


def _cmd_run(args):
    from phaforce_bench.io import check_writable
    from phaforce_bench.runner.plan import (evaluations, parse_sweep, plan_jobs, resolve_profile, sweep_jobs,
                                            video_jobs)
    from phaforce_bench.runner.report import check_results_folder, recorded_durations, update_run_record, write_report
    from phaforce_bench.runner.scheduler import plan_text, run_jobs

    profile = resolve_profile(args.profile, args.tasks, args.methods, args.trials, args.workers)
    out = Path(args.out or f"results/{profile.name}")
    check_results_folder(out, profile)
    jobs = plan_jobs(profile, out)
    for text in args.sweep:  # the same checkpoints, evaluated across a shifted parameter
        jobs += sweep_jobs(profile, out, *parse_sweep(text))
    if args.video:
        jobs += video_jobs(profile, out)
    pairs = evaluations(profile)
    if args.dry_run:
        print(plan_text(jobs, recorded_durations(out), profile.workers))
        return
    check_writable(out / "run.json", "--out")
    print(f"phaforce-bench run --profile {profile.name}: {len(pairs)} evaluations ({profile.trials} trials each) of "
          f"{len({m for m, _ in pairs})} methods on {len(profile.tasks)} tasks, {len(jobs)} jobs, {profile.workers} at "
          f"a time; writing {out}")
    command = "phaforce-bench " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    session = datetime.datetime.now().isoformat(timespec="seconds")
    history = recorded_durations(out)  # before this session's record joins it: the ETA's durations

    def record_so_far(timing):  # after every job: a killed run still reports the wall time it spent
        update_run_record(out, profile, command, timing, session)

    # A SIGTERM (the session ending, `kill`) unwinds like Ctrl-C: the scheduler stops its jobs, which leave whole
    # files only, and the same command continues the run.
    previous = signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        timing = run_jobs(jobs, out, profile.workers, on_change=record_so_far, history=history)
    finally:
        signal.signal(signal.SIGTERM, previous)
    record = update_run_record(out, profile, command, timing, session)
    text = write_report(out, profile)
    if text:
        print("\n" + text)
    print(f"wall time this session {record['sessions'][-1]['wall_s']:.0f} s, over all sessions "
          f"{record['total_wall_s']:.0f} s; tables in {out / 'tables'}, record in {out / 'run.json'}")
    if timing["failed"]:
        lines = "\n".join(f"  {name}: {why}" for name, why in timing["failed"].items())
        raise SystemExit(f"phaforce-bench run: {len(timing['failed'])} jobs did not finish:\n{lines}")


def _cmd_tables(args):
    from phaforce_bench.tables import all_tables, load_outcomes, load_summaries, summary_files, to_markdown, write_tables

    files = summary_files(args.results)
    ours, paper = all_tables(load_summaries(files), args.profile, load_outcomes(files))
    if args.out:
        write_tables(ours + paper, args.out)
    for heading, tables in (("This benchmark (simulation)", ours), ("The paper (real robot), for comparison", paper)):
        print(f"## {heading}\n")
        for table in tables:
            print(f"{table.caption}\n\n{to_markdown(table)}\n")
    if args.out:
        print(f"wrote {len(ours) + len(paper)} tables (.md, .csv, .tex) to {args.out}")


def _cmd_leaderboard(args):
    from phaforce_bench.io import atomic_write_text
    from phaforce_bench.leaderboard import leaderboard
    from phaforce_bench.tables import to_csv, to_markdown

    table = leaderboard(args.results)
    print(f"{table.caption}\n\n{to_markdown(table)}")
    if args.csv:
        atomic_write_text(args.csv, to_csv(table))
        print(f"\nwrote {args.csv}")


def _cmd_tasks(args):
    from phaforce_bench.registry import format_task_table

    print(format_task_table(args.names or None))


def _cmd_methods(args):
    from phaforce_bench.registry import METHODS

    print("| method | class | declared by |\n|---|---|---|")
    for name in METHODS.names():
        cls = METHODS.get(name)
        print(f"| {name} | `{cls.__module__}.{cls.__qualname__}` | {METHODS.reference(name) or 'register_method (this process)'} |")


def _run_imports(args):
    """The --import modules, imported before the command resolves a task or method name."""
    if args.imports:
        sys.path.insert(0, os.getcwd())  # like `python -m`: modules of the current checkout
    for module in args.imports:
        importlib.import_module(module)


def _add_import_option(p):
    p.add_argument("--import", dest="imports", action="append", default=[], metavar="MODULE",
                   help="import MODULE first: a convenience for tasks or methods registered by unpackaged "
                        "code (packaged ones are found by their entry points)")


def _cmd_collect(args):
    from phaforce_bench.collect import collect

    _run_imports(args)
    overrides = {"camera_size": args.camera_size} if args.obs == "image" else {}
    collect(args.task, args.episodes, args.out, obs_mode=args.obs, seed=args.seed, workers=args.workers,
            keep_failures=args.keep_failures, env_overrides=overrides, imports=args.imports)


def _cmd_snapshot(args):
    import imageio.v3 as iio
    import numpy as np
    import robosuite

    import robosuite_tasks  # noqa: F401  (registers the environments with robosuite)
    from phaforce_bench.constants import DEFAULT_CAMERAS

    env = robosuite.make(args.env, robots="Rizon4s", camera_size=args.size, camera_names=DEFAULT_CAMERAS)
    obs = env.reset(seed=args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = args.prefix or args.env
    for cam in DEFAULT_CAMERAS:
        iio.imwrite(out / f"{stem}_{cam}.png", obs[f"{cam}_image"])
    iio.imwrite(out / f"{stem}_cameras.png", np.concatenate([obs[f"{c}_image"] for c in DEFAULT_CAMERAS], axis=1))
    print(f"wrote {', '.join(f'{stem}_{c}.png' for c in DEFAULT_CAMERAS)} and {stem}_cameras.png to {out}/")
    env.close()


def _int_at_least(lo):
    """argparse type: an integer >= lo (argparse then exits 2 naming the option)."""

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"{value} is below the minimum {lo}")
        return value

    parse.__name__ = f"integer >= {lo}"
    return parse


def _config_override(text):
    """argparse type: "key=value" -> (key, value), the value parsed as JSON where it is JSON."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=VALUE")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def build_parser():
    parser = argparse.ArgumentParser(prog="phaforce-bench", description=__doc__.split("\n")[0])
    count, seed = _int_at_least(1), _int_at_least(0)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("tasks", help="print the task declarations: phases and corrective subspaces")
    p.add_argument("names", nargs="*")
    p.set_defaults(func=_cmd_tasks)

    p = sub.add_parser("run", help="the study in one command: collect -> train -> evaluate -> the paper's tables "
                                   "(resumable: rerun the same command to continue)")
    p.add_argument("--profile", default="quick", help="quick (the first run: charger, DP vs PhaForce, ~13 min on "
                                                      "2 cores), cpu (the whole study in state mode, hours) or paper "
                                                      "(image observations, for a GPU)")
    p.add_argument("--tasks", nargs="+", help="only these tasks")
    p.add_argument("--methods", nargs="+", help="only these methods (ablation variants run on their own tasks)")
    p.add_argument("--trials", type=count, help="evaluation trials per method and task (default: the profile's)")
    p.add_argument("--workers", type=count, help="jobs at a time, one thread each (default: the profile's)")
    p.add_argument("--out", help="results folder (default results/<profile>)")
    p.add_argument("--sweep", action="append", default=[], metavar="PARAM=V1,V2,...",
                   help="also evaluate the trained policies across a shifted parameter: an environment's (e.g. "
                        "board_raise=0,0.01,0.02,0.03,0.04, socket_offset=-0.004,0,0.004) or latency_steps=0,3,6")
    p.add_argument("--dry-run", action="store_true",
                   help="print the jobs, which are done and which would run with their estimates, and run nothing")
    p.add_argument("--video", action="store_true",
                   help="also render each evaluation's first trial to <out>/videos/<method>_<task>.mp4 (the three "
                        "cameras, the labelled and believed phase, F_n)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("tables", help="the paper's tables from evaluation records (Markdown, CSV, LaTeX), and the "
                                      "paper's own numbers beside them")
    p.add_argument("results", nargs="+", help="eval *.summary.json files, or folders holding eval_*.summary.json")
    p.add_argument("--profile", help="the profile to tabulate where the records hold several")
    p.add_argument("--out", help="also write <table>.md / .csv / .tex into this folder")
    p.set_defaults(func=_cmd_tables)

    p = sub.add_parser("leaderboard", help="results folders merged into one table ranked by average success rate")
    p.add_argument("results", nargs="+", help="results folders (of `run`, or holding eval_*.summary.json)")
    p.add_argument("--csv", help="also write the table as CSV here")
    _add_import_option(p)
    p.set_defaults(func=_cmd_leaderboard)

    p = sub.add_parser("methods", help="list the registered methods")
    p.set_defaults(func=_cmd_methods)

    p = sub.add_parser("collect", help="scripted-expert demonstrations of a task, labelled, into one HDF5 file")
    p.add_argument("--task", required=True, help="a registered task (phaforce-bench tasks lists them)")
    p.add_argument("--episodes", type=count, default=80, help="demonstrations to keep (default 80, as in the paper)")
    p.add_argument("--out", required=True, help="dataset file, e.g. data/usb.hdf5 (rerun to resume)")
    p.add_argument("--obs", choices=("state", "image"), default="state")
    p.add_argument("--seed", type=seed, default=0, help="episode i uses seed S + i")
    p.add_argument("--workers", type=count, default=1, help="spawned worker processes")
    p.add_argument("--keep-failures", action="store_true", help="keep episodes 0..N-1 whatever their outcome")
    p.add_argument("--camera-size", type=_int_at_least(8), default=84, help="image size in image mode")
    _add_import_option(p)
    p.set_defaults(func=_cmd_collect)

    p = sub.add_parser("train", help="train a method on a collected dataset")
    p.add_argument("--method", required=True, help="a registered method (phaforce-bench methods lists them)")
    p.add_argument("--task", required=True)
    p.add_argument("--data", required=True, help="dataset from phaforce-bench collect")
    p.add_argument("--profile", default="cpu", help="smoke, quick, cpu or paper")
    p.add_argument("--out", required=True, help="run folder (policy.pt, train_state.pt, log.csv)")
    p.add_argument("--steps", type=count, help="override the profile's training steps")
    p.add_argument("--obs", choices=("state", "image"), help="override the profile's observation mode")
    p.add_argument("--set", action="append", default=[], type=_config_override, metavar="KEY=VALUE",
                   help="override one config field on top of the profile (VALUE as JSON, else a string), "
                        "e.g. --set gripper_obs=none --set train_steps=3000")
    p.add_argument("--resume", action="store_true", help="continue the run in --out after a kill")
    p.add_argument("--resume-if-present", action="store_true",
                   help="continue the run in --out if there is one, else start it (the runner's form); a finished "
                        "run is left as it is")
    _add_import_option(p)
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("eval", help="evaluate a checkpoint through the slow-fast executor")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--task", required=True)
    p.add_argument("--trials", type=count, default=20)
    p.add_argument("--seed", type=seed, default=0, help="trial i uses seed S + i")
    p.add_argument("--latency", type=seed, default=3, help="simulated planner latency L in control steps")
    p.add_argument("--inference-steps", type=count, help="DDIM steps per planning call (default: the config's, "
                                                           "the paper's 10)")
    p.add_argument("--video", help="write the first trial's video here (.mp4 or .gif): the three cameras, the "
                                   "labelled and the believed phase, F_n")
    p.add_argument("--out", help="per-trial JSONL (default: beside the checkpoint)")
    p.add_argument("--resume", action="store_true", help="reuse the finished trials an interrupted evaluation of "
                                                         "the same run left (its .partial progress file)")
    p.add_argument("--env", action="append", default=[], type=_config_override, metavar="KEY=VALUE",
                   help="set an environment parameter on top of the task's, e.g. --env board_raise=0.02 (recorded)")
    _add_import_option(p)
    p.set_defaults(func=_cmd_eval)

    p = sub.add_parser("plot", help="one episode's contact probability, phase belief and F_z (the paper's force figure)")
    p.add_argument("--checkpoint", required=True, help="a policy with a phase predictor (phaforce and its variants)")
    p.add_argument("--task", required=True)
    p.add_argument("--seed", type=seed, default=0, help="the episode's seed")
    p.add_argument("--out", required=True, help="figure file (.png or .pdf)")
    _add_import_option(p)
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser("validity", help="benchmark validity: expert success, force being necessary (BENCHMARKS.md)")
    p.add_argument("--episodes", type=count, default=20)
    p.add_argument("--seed", type=seed, default=1000, help="first seed (tests use other seeds)")
    p.add_argument("--tasks", nargs="*", help="default: every registered task")
    p.add_argument("--out", help="also write the figures as JSON here")
    p.set_defaults(func=_cmd_validity)

    p = sub.add_parser("perf", help="measure simulation, rendering, planning (--plan) or training (--train) speed")
    p.add_argument("--physics-steps", type=count, default=960)
    p.add_argument("--camera-steps", type=count, default=240)
    p.add_argument("--size", type=_int_at_least(8), default=84, help="camera image size in pixels")
    p.add_argument("--out", help="also write the figures as JSON here")
    p.add_argument("--plan", action="store_true", help="time Slow planning calls (10 DDIM steps) instead")
    p.add_argument("--train", action="store_true", help="time training (samples/s) in state and image mode instead")
    p.add_argument("--corrector", action="store_true", help="time the f_c corrector calls (PhaForce's CAP and Fast, RDP's decoder) instead")
    p.add_argument("--methods", nargs="*", help="--plan / --corrector: the methods timed (default dp dp_force / phaforce)")
    p.add_argument("--state-data", help="--train: a state-mode dataset")
    p.add_argument("--image-data", help="--train: an image-mode dataset of the same task")
    p.add_argument("--threads", type=count, help="torch threads for --plan / --train")
    p.set_defaults(func=_cmd_perf)

    p = sub.add_parser("snapshot", help="save one image from each camera")
    p.add_argument("--env", default="ContactRichEnv", help="robosuite environment name")
    p.add_argument("--out", default="docs/images")
    p.add_argument("--size", type=_int_at_least(8), default=256)
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--prefix", help="file name prefix (default: the env name)")
    p.set_defaults(func=_cmd_snapshot)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, FileNotFoundError, ModuleNotFoundError) as e:
        # Bad input: say what was wrong, without a traceback from deep inside a library.
        print(f"phaforce-bench {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # the system refused (disk full, permissions): say which file and why
        print(f"phaforce-bench {args.command}: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
