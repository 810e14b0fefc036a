"""`phaforce-bench collect`: scripted-expert demonstrations of a task, labelled, in one HDF5 file.

Resumable and crash-safe. Each finished episode is first written to its own shard file
(`<out>.episodes/episode_<i>.hdf5`, write-then-rename); every few episodes and at the end the shards
are merged with the existing dataset into a new file that replaces `<out>` by rename. A killed run
therefore leaves the last complete `<out>` (whole episodes only) plus finished shards, and rerunning
the same command only runs the missing episodes. Episodes run in spawned worker processes (EGL
contexts do not survive fork).

`--episodes N` is the number of demonstrations in the file: without `--keep-failures` only
successful episodes are kept and further seeds are tried until N succeed (at most 3N attempts);
with `--keep-failures` episodes 0..N-1 are kept whatever their outcome.
"""

import importlib
import json
import multiprocessing as mp
import os
from pathlib import Path

import h5py
import numpy as np

from phaforce_bench.lib.checks import check_int
from phaforce_bench.core.dataset import DatasetError, demo_keys, read_metadata, write_episode
from phaforce_bench.core.rollout import rollout_expert
from phaforce_bench.lib.version import code_version
from phaforce_bench.lib.io import check_writable
from phaforce_bench.core.registry import TASKS, get_task

MAX_ATTEMPTS_FACTOR = 3
CONSOLIDATE_EVERY = 10


# ------------------------------------------------------------------ workers
_WORKER = {}


def _worker_init(task_name, imports, obs_mode, env_overrides):
    for module in imports:  # modules that register tasks at run time (unpackaged code)
        importlib.import_module(module)
    spec = get_task(task_name)  # entry-point tasks are found by name
    _WORKER.update(spec=spec, obs_mode=obs_mode, env=spec.make_env(obs_mode, **env_overrides))


def _shard_path(shard_dir, index):
    return Path(shard_dir) / f"episode_{index:05d}.hdf5"


def _run_episode(job):
    """Run episode `index` with `seed`, write its shard (write-then-rename), return a summary dict."""
    index, seed, shard_dir = job
    spec, env = _WORKER["spec"], _WORKER["env"]
    summary = {"index": index, "seed": seed, "success": False, "reason": "", "length": 0, "agreement": float("nan")}
    path = _shard_path(shard_dir, index)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        episode = rollout_expert(env, spec, seed, record_images=_WORKER["obs_mode"] == "image")
        labels = spec.labeller(episode.signals, episode.geometry)
        agreement = float(np.mean(np.asarray(labels[1]) == episode.expert_phase))
        summary.update(success=episode.success, reason=episode.termination_reason, length=episode.length,
                       agreement=agreement)
        with h5py.File(tmp, "w") as f:
            write_episode(f.create_group("demo"), episode, labels, agreement, states=episode.states)
            f.attrs.update({k: v for k, v in summary.items()})
    except Exception as e:  # a crash in one episode is recorded as its failure, not the run's
        summary.update(success=False, reason=f"error: {type(e).__name__}: {e}")
        with h5py.File(tmp, "w") as f:
            f.attrs.update({k: v for k, v in summary.items()})
    os.replace(tmp, path)
    return summary


# ------------------------------------------------------------ consolidation
def _dataset_attrs(spec, obs_mode, seed, env_kwargs, attempts):
    return {
        "env_args": json.dumps({"env_name": spec.env_name, "type": 1, "env_kwargs": env_kwargs}),
        "task": spec.name,
        "obs_mode": obs_mode,
        "phases": json.dumps(list(spec.phase_names)),
        "code_version": code_version(),
        "seed": int(seed),
        "attempts": json.dumps(attempts, sort_keys=True),
    }


def _read_attempts(out):
    if not Path(out).exists():
        return {}
    return {int(k): v for k, v in read_metadata(out).get("attempts", {}).items()}


def consolidate(out, shard_dir, spec, obs_mode, seed, env_kwargs, keep_failures):
    """Merge `<out>` and the finished shards into a new file, rename it over `<out>`, drop merged shards."""
    out, shard_dir = Path(out), Path(shard_dir)
    shards = sorted(shard_dir.glob("episode_*.hdf5"))
    attempts = _read_attempts(out)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    total = 0
    with h5py.File(tmp, "w") as dst:
        data = dst.create_group("data")
        if out.exists():
            with h5py.File(out, "r") as old:
                for name in demo_keys(old):
                    old.copy(old["data"][name], data, name)
                    total += int(old["data"][name].attrs["num_samples"])
        for shard in shards:
            with h5py.File(shard, "r") as src:
                info = {k: (v.item() if hasattr(v, "item") else v) for k, v in src.attrs.items()}
                index = int(info["index"])
                keep = "demo" in src and (bool(info["success"]) or keep_failures)
                name = f"demo_{index}"
                if keep and name not in data:
                    src.copy(src["demo"], data, name)
                    total += int(info["length"])
                attempts[index] = {"seed": int(info["seed"]), "success": bool(info["success"]),
                                   "reason": str(info["reason"]), "kept": bool(keep)}
        data.attrs.update(_dataset_attrs(spec, obs_mode, seed, env_kwargs, attempts))
        data.attrs["total"] = total
    os.replace(tmp, out)
    for shard in shards:
        shard.unlink()
    return attempts


def _check_compatible(out, spec, obs_mode, seed, env_kwargs):
    """An existing <out> must be a readable dataset of the same task, obs mode, base seed and environment
    arguments (--env: one dataset, one environment)."""
    meta = read_metadata(out)  # DatasetError naming the file if corrupt
    want = {"task": spec.name, "obs_mode": obs_mode, "seed": seed}
    have = {k: (meta.get(k).item() if hasattr(meta.get(k), "item") else meta.get(k)) for k in want}
    if have != want:
        raise DatasetError(f"{out}: holds {have}, this run asks for {want}; choose another --out")
    had = meta.get("env_args", {}).get("env_kwargs")
    if had is not None and had != json.loads(json.dumps(env_kwargs)):  # as the file stores them
        raise DatasetError(f"{out}: collected with environment arguments {had}, this run asks for {env_kwargs}; "
                           "choose another --out")


def _drop_if_empty(out, shard_dir):
    """Remove `<out>` if it holds no episode (`train` refuses such a file; a rerun recreates it), and the shard
    folder if empty: what an interrupted first run leaves."""
    out, shard_dir = Path(out), Path(shard_dir)
    if out.exists():
        with h5py.File(out, "r") as f:
            empty = not demo_keys(f)
        if empty:
            out.unlink()
    if shard_dir.is_dir() and not any(shard_dir.iterdir()):
        shard_dir.rmdir()


# ---------------------------------------------------------------- collect
def collect(task, episodes, out, obs_mode="state", seed=0, workers=1, keep_failures=False,
            env_overrides=None, progress=True, log=print, imports=(), camera_size=None):
    """Collect `episodes` demonstrations of `task` into `out`; returns a summary dict.

    env_overrides: parameters the task's environment declares (--env), checked before any episode runs;
    camera_size: the image size in image mode (default the environment's). Both are recorded in the dataset.
    Workers look the task up by name. A task registered at run time (register_task, not an entry
    point) is found by spawned workers only through `imports`: modules they import first.
    """
    from tqdm import tqdm

    spec = get_task(task)
    episodes = check_int("episodes", episodes, lo=1)
    seed = check_int("seed", seed, lo=0)
    workers = check_int("workers", workers, lo=1)
    if obs_mode not in ("image", "state"):
        raise ValueError(f"--obs {obs_mode!r}: expected 'image' or 'state'")
    env_overrides = spec.check_env_overrides(env_overrides or {})
    if camera_size is not None:
        env_overrides["camera_size"] = check_int("camera_size", camera_size, lo=1)
    check_writable(out, "--out")
    env_kwargs = {**spec.env_kwargs, "obs_mode": obs_mode, **env_overrides}
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    shard_dir = out.with_name(out.name + ".episodes")
    shard_dir.mkdir(exist_ok=True)
    if out.exists():
        _check_compatible(out, spec, obs_mode, seed, env_kwargs)

    def cons():
        return consolidate(out, shard_dir, spec, obs_mode, seed, env_kwargs, keep_failures)

    attempts = cons()  # fold in shards a killed run left behind
    max_attempts = episodes if keep_failures else MAX_ATTEMPTS_FACTOR * episodes

    def n_kept():
        return sum(1 for a in attempts.values() if a["kept"])

    bar = tqdm(total=episodes, initial=min(n_kept(), episodes), desc=f"collect {task}", unit="demo",
               disable=not progress)
    imports = tuple(imports)
    if workers > 1 and TASKS.reference(spec.name) is None and not imports:
        raise ValueError(f"task {spec.name!r} was registered at run time, so spawned workers cannot find it: "
                         f"declare it as an entry point (group phaforce_bench.tasks), pass imports=[module] "
                         f"(--import MODULE), or collect with workers=1")
    init_args = (spec.name, imports, obs_mode, env_overrides)
    pool = None
    if workers > 1:
        pool = mp.get_context("spawn").Pool(workers, initializer=_worker_init, initargs=init_args)
    else:
        _worker_init(*init_args)
    try:
        since = 0
        while n_kept() < episodes:
            todo = [i for i in range(max_attempts) if i not in attempts]
            if not keep_failures:
                todo = todo[: episodes - n_kept()]
            if not todo:
                break
            jobs = [(i, seed + i, str(shard_dir)) for i in todo]
            results = pool.imap_unordered(_run_episode, jobs) if pool else map(_run_episode, jobs)
            for summary in results:
                attempts[summary["index"]] = {"seed": summary["seed"], "success": summary["success"],
                                              "reason": summary["reason"], "kept": False}
                bar.update(1 if (summary["success"] or keep_failures) else 0)
                done = len(attempts)
                bar.set_postfix(success=f"{sum(a['success'] for a in attempts.values())}/{done}")
                since += 1
                if since >= CONSOLIDATE_EVERY:
                    attempts = cons()
                    since = 0
            attempts = cons()
            since = 0
    except KeyboardInterrupt:  # Ctrl-C: stop the workers now; the finished shards stay for the rerun to fold in
        if pool:
            pool.terminate()
            pool.join()
            pool = None
        _drop_if_empty(out, shard_dir)
        raise
    finally:
        bar.close()
        if pool:
            pool.close()
            pool.join()
    attempts = cons()
    if not any(shard_dir.iterdir()):
        shard_dir.rmdir()
    return summarize(out, attempts, log)


def summarize(out, attempts, log=print):
    n = len(attempts)
    successes = sum(a["success"] for a in attempts.values())
    kept = sum(a["kept"] for a in attempts.values())
    agreements = []
    with h5py.File(out, "r") as f:
        for name in demo_keys(f):
            agreements.append(float(f["data"][name].attrs["label_agreement"]))
    summary = {
        "attempts": n, "successes": successes, "success_rate": successes / n if n else float("nan"),
        "kept": kept, "label_agreement": float(np.mean(agreements)) if agreements else float("nan"),
        "failures": {i: a["reason"] for i, a in sorted(attempts.items()) if not a["success"]},
    }
    log(f"{out}: {kept} demos kept; expert success {successes}/{n} = {100 * summary['success_rate']:.1f} %; "
        f"labeller/expert phase agreement {100 * summary['label_agreement']:.1f} %")
    for i, reason in summary["failures"].items():
        log(f"  episode {i} (seed {attempts[i]['seed']}) failed: {reason}")
    return summary


# ---------------------------------------------------------------- `phaforce-bench collect`
def add_arguments(p):
    from phaforce_bench.app.options import COUNT, SEED, add_import_option, config_override, int_at_least

    p.add_argument("--task", required=True, help="a registered task (phaforce-bench tasks lists them)")
    p.add_argument("--episodes", type=COUNT, default=80, help="demonstrations to keep (default 80, as in the paper)")
    p.add_argument("--out", required=True, help="dataset file, e.g. data/usb.hdf5 (rerun to resume)")
    p.add_argument("--obs", choices=("state", "image"), default="state")
    p.add_argument("--seed", type=SEED, default=0, help="episode i uses seed S + i")
    p.add_argument("--workers", type=COUNT, default=1, help="spawned worker processes")
    p.add_argument("--keep-failures", action="store_true", help="keep episodes 0..N-1 whatever their outcome")
    p.add_argument("--camera-size", type=int_at_least(8), default=84, help="image size in image mode")
    p.add_argument("--env", action="append", default=[], type=config_override, metavar="KEY=VALUE",
                   help="set a parameter the task's environment declares, e.g. --env board_raise=0.02 (checked "
                        "before any episode runs, recorded in the dataset)")
    add_import_option(p)


def main(args):
    from phaforce_bench.app.options import check_seed_range, run_imports, warn_above_cores

    run_imports(args)
    check_seed_range(args.seed, args.episodes if args.keep_failures else MAX_ATTEMPTS_FACTOR * args.episodes)
    warn_above_cores("collect", args.workers, "each episode runs slower")
    collect(args.task, args.episodes, args.out, obs_mode=args.obs, seed=args.seed, workers=args.workers,
            keep_failures=args.keep_failures, env_overrides=dict(args.env), imports=args.imports,
            camera_size=args.camera_size if args.obs == "image" else None)
