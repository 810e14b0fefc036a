"""Demonstration files in the robomimic HDF5 layout, written crash-safely and read with clear errors.

Layout (one file per task):

    data/                      attrs: total, env_args (JSON: env_name, type, env_kwargs), task, obs_mode,
                                      phases (JSON), code_version, seed, attempts (JSON: seed -> outcome)
    data/demo_<i>/             attrs: seed, success, termination_reason, num_samples, geometry (JSON),
                                      label_agreement
        actions      (T, 8)    executed action a_t: TCP position, quaternion xyzw, gripper width
        obs/wrench   (T, 6)    TCP-frame wrench (the wrench_hist source: window it with edge padding)
        obs/tcp_pose (T, 7), obs/gripper_width (T, 1), obs/object_state (T, D) (the perceived state)
        obs/<cam>_image (T, H, W, 3) uint8 (image mode)
        labels/contact (T,) uint8, labels/phase (T,) int64   from the task's labeller
        expert_phase (T,)      the expert's own phase (for the labeller-agreement figure only)
        evaluate/<key> (T,)    the env's evaluate() dict after each step
        rewards (T,), dones (T,), states (T, S) (MuJoCo state after reset/step, for replay)

Episode i uses seed S + i and is stored as demo_<i>.
"""

import json
from pathlib import Path

import h5py
import numpy as np

REQUIRED_DEMO_KEYS = ("actions", "obs/wrench", "obs/tcp_pose", "obs/gripper_width", "labels/contact", "labels/phase")
IMAGE_COMPRESSION = "lzf"  # fast and lossless; camera frames of simple scenes compress well


class DatasetError(ValueError):
    """A dataset file that cannot be used, with the file, demo and key named."""


def write_episode(group, episode, labels, agreement, states=None):
    """Write one Episode (phaforce_bench.core.rollout) into an open h5py group (a demo_<i>)."""
    contact, phase = labels
    group.attrs["seed"] = int(episode.seed)
    group.attrs["success"] = bool(episode.success)
    group.attrs["termination_reason"] = str(episode.termination_reason)
    group.attrs["num_samples"] = int(episode.length)
    group.attrs["geometry"] = json.dumps(episode.geometry)
    group.attrs["label_agreement"] = float(agreement)
    group.create_dataset("actions", data=episode.actions)
    for key, value in episode.signals.items():
        group.create_dataset(f"obs/{key}", data=value)
    for key, value in episode.images.items():
        group.create_dataset(f"obs/{key}", data=value, compression=IMAGE_COMPRESSION, chunks=(1,) + value.shape[1:])
    group.create_dataset("labels/contact", data=np.asarray(contact, dtype=np.uint8))
    group.create_dataset("labels/phase", data=np.asarray(phase, dtype=np.int64))
    group.create_dataset("expert_phase", data=episode.expert_phase)
    rewards = np.array([float(e.get("success", False)) for e in episode.evaluations])
    group.create_dataset("rewards", data=rewards)
    dones = np.zeros(episode.length, dtype=np.uint8)
    dones[-1] = 1
    group.create_dataset("dones", data=dones)
    if states is not None:
        group.create_dataset("states", data=states)
    for key in episode.evaluations[0] if episode.evaluations else ():
        values = [e[key] for e in episode.evaluations]
        if all(isinstance(v, (bool, int, float, np.bool_, np.integer, np.floating)) for v in values):
            group.create_dataset(f"evaluate/{key}", data=np.asarray(values, dtype=np.float64))


def wrench_history(wrench, h_w=36):
    """(T, 6) per-step wrench -> (T, H_w, 6) histories, oldest first, padded with the first sample.

    This reproduces the env's `wrench_hist` exactly: its ring buffer starts filled with the reset reading.
    """
    wrench = np.asarray(wrench)
    padded = np.concatenate((np.repeat(wrench[:1], h_w - 1, axis=0), wrench))
    idx = np.arange(len(wrench))[:, None] + np.arange(h_w)[None, :]
    return padded[idx]


def _open(path, mode="r"):
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"{path}: no such dataset file")
    try:
        return h5py.File(path, mode)
    except OSError as e:
        raise DatasetError(f"{path}: not a readable HDF5 file (corrupt or truncated?): {e}") from None


def demo_keys(f):
    """demo_<i> names sorted by i."""
    return sorted(f["data"].keys(), key=lambda k: int(k.split("_")[-1]))


def read_metadata(path):
    """The dataset's top-level attributes (task, env_args, obs_mode, attempts, ...), decoded."""
    with _open(path) as f:
        if "data" not in f:
            raise DatasetError(f"{path}: missing group 'data' (not a robomimic-layout dataset)")
        attrs = dict(f["data"].attrs)
    for key in ("env_args", "phases", "attempts"):
        if key in attrs:
            attrs[key] = json.loads(attrs[key])
    return attrs


def load_demo(f, path, name, keys=None):
    """Arrays of one demo as a dict; errors name the file, the demo and the key (missing, NaN/Inf)."""
    if name not in f["data"]:
        raise DatasetError(f"{path}: no demo {name!r}")
    group = f["data"][name]
    out = {}
    for key in keys or REQUIRED_DEMO_KEYS:
        if key not in group:
            raise DatasetError(f"{path}: demo {name!r} is missing key {key!r}")
        try:
            value = group[key][()]
        except OSError as e:
            raise DatasetError(f"{path}: demo {name!r} key {key!r} cannot be read (truncated?): {e}") from None
        if value.dtype.kind == "f" and not np.all(np.isfinite(value)):
            bad = np.argwhere(~np.isfinite(value))[0]
            raise DatasetError(f"{path}: demo {name!r} key {key!r} has a non-finite value at index {tuple(bad)}")
        out[key] = value
    return out


def validate_dataset(path, task=None):
    """Check a dataset end to end (layout, keys, finiteness, label ranges); returns its metadata.

    With `task` (a TaskSpec), also checks that the file belongs to that task.
    """
    meta = read_metadata(path)
    if task is not None and meta.get("task") != task.name:
        raise DatasetError(f"{path}: dataset of task {meta.get('task')!r}, expected {task.name!r}")
    with _open(path) as f:
        for name in demo_keys(f):
            demo = load_demo(f, path, name)
            n = len(demo["actions"])
            for key, value in demo.items():
                if len(value) != n:
                    raise DatasetError(f"{path}: demo {name!r} key {key!r} has {len(value)} steps, actions have {n}")
            if task is not None and demo["labels/phase"].max(initial=0) >= task.num_phases:
                raise DatasetError(f"{path}: demo {name!r} key 'labels/phase' has index >= {task.num_phases} phases")
    return meta
