"""The one training dataset every method reads, and the inference-time view of the same observations.

A sample is one (demo, t) pair of a collected dataset (phaforce_bench.core.dataset's layout):

    obs/wrench_hist    (n_obs, H_w, 6) float32  w_t^hist, rebuilt with dataset.wrench_history (= the env's ring buffer)
    obs/proprio        (n_obs, 10) float32      s_t = TCP position + rot6d(TCP quaternion) + gripper width
                                                (9 without the width: gripper_obs="none")
    obs/object_state   (n_obs, D) float32       perceived object state [obs_mode "state"]
    obs/<cam>_image    (n_obs, H, W, 3) uint8   [obs_mode "image"]
    action             (H_a, 10) float32        a_t..a_{t+H_a-1} in the 10-D action space (pos, rot6d, width)
    action_is_pad      (H_a,) bool              steps past the episode end (the last action repeated)
  optional fields, each present when a method asks for it (Policy.dataset_fields; default: all):
    wrench_future      (H_a, 6) float32         ["wrench_future"]
    contact, phase     () int64                 ["labels"] the labeller's labels at t
    contact_target     () float32               ["label_targets"] y_t^c = OR_{i=1..K_f} contact_{t+i}
    phase_target       () int64                 ["label_targets"] y_t^phase = phase_{t+delta}
    teacher_targets    (K, 6) float32           ["teacher_targets"] delta_xi*_{t,k}: each phase's physical-prior
                                                teacher on the wrench at t (TaskSpec.teacher_targets)
    action_history     (n_hist, 10) float32     ["action_history"] the commanded actions a_{t-n_hist+1..t}
                                                (the Fast corrector's h_t^slow; frame 0 repeated before the start)

Observation frames are t-n_obs+1..t (frame 0 repeated before the episode start); future windows past
the episode end take the last step. At deployment `obs_from_history` turns the env's last observation
dicts into the same "obs" dict, through the same `proprio_from_env`, so training and deployment see
identical features.
"""

from pathlib import Path

import h5py
import numpy as np
import torch

from phaforce_bench.lib.checks import check_height_jitter
from phaforce_bench.core.dataset import (
    DatasetError,
    demo_keys,
    load_demo,
    read_metadata,
    validate_dataset,
    wrench_history,
)
from phaforce_bench.lib.constants import DEFAULT_CAMERAS, OBS_MODES, proprio_dim
from phaforce_bench.lib.geometry import action8_to_action10, quat_to_rot6d

# Optional sample fields by the name a method requests them with (Policy.dataset_fields).
OPTIONAL_FIELDS = {"wrench_future": ("wrench_future",), "labels": ("contact", "phase"),
                   "label_targets": ("contact_target", "phase_target"), "teacher_targets": ("teacher_targets",),
                   "action_history": ("action_history",)}
CONTACT_FUTURE_WINDOW = 8  # K_f, the paper's default
PHASE_OFFSET = 3  # delta, the paper's default
ACTION_HISTORY = 4  # n_hist: steps of h_t^slow (the paper says "a short history"; 4 steps = one f_s period)


def proprio_from_env(tcp_pose, gripper_width, gripper_obs="width", held_below=None, held_above=0.0):
    """s_t = position + rot6d(quaternion) [+ width | + a bit].  tcp_pose (..., 7), gripper_width (..., 1) ->
    (..., 10) float32, (..., 9) with gripper_obs="none" (the planner does not see its own gripper), or
    (..., 10) with gripper_obs="binary": 1.0 where the width is below `held_below` (m), else 0.0, or with
    gripper_obs="grasp_window": 1.0 where it is between `held_above` and `held_below`, else 0.0."""
    proprio_dim(gripper_obs)  # the one check of the name
    if gripper_obs in ("binary", "grasp_window") and not (held_below and held_below > 0):
        raise ValueError(f"gripper_obs={gripper_obs!r} needs the task's held-width threshold (TaskSpec."
                         f"gripper_held_below, m > 0); got {held_below!r}")
    if gripper_obs == "grasp_window" and not (held_above and 0 < held_above < held_below):
        raise ValueError(f"gripper_obs='grasp_window' needs the task's closed-past-the-object width (TaskSpec."
                         f"gripper_held_above, 0 < m < gripper_held_below = {held_below!r}); got {held_above!r}")
    tcp_pose = np.asarray(tcp_pose, dtype=np.float64)
    width = np.asarray(gripper_width, dtype=np.float64)
    if tcp_pose.shape[-1] != 7:
        raise ValueError(f"tcp_pose has shape {tcp_pose.shape}: expected (..., 7) = position (3) + quaternion xyzw (4)")
    if width.shape[-1:] != (1,):
        width = width[..., None]  # a scalar width per step
    if gripper_obs == "binary":
        width = (width < held_below).astype(np.float64)
    elif gripper_obs == "grasp_window":
        width = ((width > held_above) & (width < held_below)).astype(np.float64)
    parts = [tcp_pose[..., :3], quat_to_rot6d(tcp_pose[..., 3:7])] + ([width] if gripper_obs != "none" else [])
    return np.concatenate(parts, -1).astype(np.float32)


def snap_to_levels(width, levels):
    """Each width (any shape) replaced by the nearest of the declared gripper command levels (m)."""
    levels = np.asarray(levels, dtype=np.float64)
    width = np.asarray(width, dtype=np.float64)
    return levels[np.argmin(np.abs(width[..., None] - levels), axis=-1)]


def _required_env_keys(obs_mode, cameras):
    keys = ["wrench_hist", "tcp_pose", "gripper_width"]
    return keys + (["object_state"] if obs_mode == "state" else [f"{cam}_image" for cam in cameras])


def _check_obs_mode(obs_mode, cameras):
    if obs_mode not in OBS_MODES:
        raise ValueError(f"obs_mode {obs_mode!r}: expected one of {OBS_MODES}")
    if obs_mode == "image" and not cameras:
        raise ValueError("obs_mode 'image' needs at least one camera")


def obs_from_history(history, obs_mode, cameras=DEFAULT_CAMERAS, n_obs_steps=2, gripper_obs="width",
                     held_below=None, held_above=0.0):
    """The dataset's "obs" dict from the last env observation dicts (oldest first), as numpy arrays.

    history: list of env obs dicts; fewer than n_obs_steps (episode start) -> the first is repeated,
    more -> the last n_obs_steps are used. Returns {"wrench_hist": (n_obs, H_w, 6) float32,
    "proprio": (n_obs, 10) float32, "object_state": (n_obs, D) float32 [state] |
    "<cam>_image": (n_obs, H, W, 3) uint8 [image]}.
    """
    _check_obs_mode(obs_mode, cameras)
    if n_obs_steps < 1:
        raise ValueError(f"n_obs_steps={n_obs_steps}: expected at least 1")
    history = list(history)
    if not history:
        raise ValueError("obs_from_history needs at least one observation")
    for i, obs in enumerate(history):
        for key in _required_env_keys(obs_mode, cameras):
            if key not in obs:
                raise ValueError(f"observation {i} of the history has no key {key!r}, needed by obs_mode={obs_mode!r} "
                                 f"(it has {sorted(obs)})")
    frames = history[-n_obs_steps:]
    frames = [frames[0]] * (n_obs_steps - len(frames)) + frames  # pad the episode start with the first frame

    def stack(key, dtype):
        return np.stack([np.asarray(obs[key]) for obs in frames]).astype(dtype, copy=False)

    out = {
        "wrench_hist": stack("wrench_hist", np.float32),
        "proprio": proprio_from_env(stack("tcp_pose", np.float64),
                                    np.stack([np.atleast_1d(obs["gripper_width"]) for obs in frames]), gripper_obs,
                                    held_below, held_above),
    }
    if obs_mode == "state":
        out["object_state"] = stack("object_state", np.float32)
    else:
        for cam in cameras:
            out[f"{cam}_image"] = stack(f"{cam}_image", np.uint8)
    return out


def split_demos(path, val_fraction=0.1, seed=0):
    """Deterministic (train_names, val_names) split of a dataset's demos, each in demo order.

    With >= 2 demos both parts hold at least one; a single demo goes to train.
    """
    if not 0.0 < val_fraction < 1.0:
        raise ValueError(f"val_fraction={val_fraction}: expected a fraction in (0, 1)")
    read_metadata(path)  # DatasetError naming the file if it is not a dataset
    with h5py.File(path, "r") as f:
        names = demo_keys(f)
    if len(names) < 2:
        return list(names), []
    n_val = int(np.clip(round(val_fraction * len(names)), 1, len(names) - 1))
    val = set(np.random.default_rng(seed).permutation(len(names))[:n_val].tolist())
    return ([n for i, n in enumerate(names) if i not in val], [n for i, n in enumerate(names) if i in val])


Z = 2  # the height's index in s_t and in an action: TCP position (x, y, z) first


def shift_heights(obs, offset, object_height_dims=()):
    """Raise the observed absolute heights in `obs` (key -> tensor (..., T, dim)) by `offset`, in place: the TCP's z
    in s_t (proprio[..., Z]) and the task's object heights (TaskSpec.object_height_dims of object_state), as if the
    scene stood that much higher. offset: a float, or a tensor of the batch's shape (...) with one offset per sample,
    the same at every frame. Forces and everything relative stay as they are."""
    offset = torch.as_tensor(offset, dtype=obs["proprio"].dtype)[..., None]  # over the frames
    obs["proprio"][..., Z] += offset
    if object_height_dims and "object_state" in obs:
        obs["object_state"][..., list(object_height_dims)] += offset[..., None]


def _window_index(length, offsets):
    """(T, len(offsets)) step indices t + offset, clamped to the episode [0, T-1]."""
    return np.clip(np.arange(length)[:, None] + np.asarray(offsets)[None, :], 0, length - 1)


class SequenceDataset(torch.utils.data.Dataset):
    """Every step of the selected demos as one training sample (keys and shapes in the module docstring).

    Everything is loaded into memory at construction and a flat index is built, so that
    __getitem__ is numpy slicing only. `index[i]` = (position of the demo in `demos`, t) of item i.
    """

    def __init__(self, path, task=None, obs_mode="state", cameras=DEFAULT_CAMERAS, n_obs_steps=2, horizon=16,
                 wrench_window=36, contact_future_window=CONTACT_FUTURE_WINDOW, phase_offset=PHASE_OFFSET,
                 demos=None, fields=None, gripper_obs="width", gripper_levels=None, action_history=ACTION_HISTORY,
                 height_jitter=0.0):
        _check_obs_mode(obs_mode, cameras)
        fields = tuple(OPTIONAL_FIELDS) if fields is None else tuple(fields)
        unknown = sorted(set(fields) - set(OPTIONAL_FIELDS))
        if unknown:
            raise ValueError(f"unknown dataset field(s) {unknown}: expected some of {sorted(OPTIONAL_FIELDS)}")
        self.fields = fields
        self.gripper_obs = gripper_obs
        self.gripper_levels = tuple(gripper_levels) if gripper_levels else None  # snap the width targets
        for name, value, low in (("n_obs_steps", n_obs_steps, 1), ("horizon", horizon, 1),
                                 ("wrench_window", wrench_window, 1),
                                 ("contact_future_window", contact_future_window, 1),
                                 ("phase_offset", phase_offset, 0), ("action_history", action_history, 1)):
            if int(value) != value or value < low:
                raise ValueError(f"{name}={value}: expected an integer >= {low}")
        self.path = Path(path)
        self.obs_mode = obs_mode
        self.cameras = tuple(cameras) if obs_mode == "image" else ()
        self.n_obs_steps, self.horizon, self.wrench_window = n_obs_steps, horizon, wrench_window
        self.contact_future_window, self.phase_offset = contact_future_window, phase_offset  # K_f, delta
        self.action_history = action_history  # n_hist
        check_height_jitter(height_jitter, obs_mode)
        self.height_jitter = float(height_jitter)  # PolicyConfig.height_jitter: U(-h, h) per sample, m

        self.metadata = read_metadata(self.path)
        self.task = self._resolve_task(task)
        validate_dataset(self.path, self.task)  # layout, required keys, NaN/Inf, lengths, phase range
        self._load(demos)

    # ------------------------------------------------------------------ loading
    def _resolve_task(self, task):
        from phaforce_bench.core.registry import get_task

        file_task = self.metadata.get("task")
        if task is not None:
            want = task if isinstance(task, str) else task.name
            if file_task != want:
                raise DatasetError(f"{self.path}: dataset of task {file_task!r}, expected {want!r}")
            if not isinstance(task, str):
                return task
        try:
            return get_task(file_task)
        except ValueError as e:
            raise DatasetError(f"{self.path}: dataset of task {file_task!r}, not a registered task ({e})") from None

    def _obs_keys(self):
        return ["obs/object_state"] if self.obs_mode == "state" else [f"obs/{cam}_image" for cam in self.cameras]

    def _load(self, demos):
        with h5py.File(self.path, "r") as f:
            names = demo_keys(f)
            demos = tuple(names if demos is None else [demos] if isinstance(demos, str) else demos)
            if not demos:
                raise DatasetError(f"{self.path}: no demos selected")
            unknown = [d for d in demos if d not in f["data"]]
            if unknown:
                raise DatasetError(f"{self.path}: no demo(s) {unknown} (it has {len(names)}: {names[:3]}...)")
            if len(set(demos)) != len(demos):
                raise DatasetError(f"{self.path}: demos {list(demos)} name a demo more than once")
            for name in demos:
                for key in self._obs_keys():
                    if key not in f["data"][name]:
                        raise DatasetError(
                            f"{self.path}: demo {name!r} is missing key {key!r}, needed by obs_mode={self.obs_mode!r} "
                            f"(the file was collected with obs_mode={self.metadata.get('obs_mode')!r})")
            keys = ("actions", "obs/wrench", "obs/tcp_pose", "obs/gripper_width", "labels/contact", "labels/phase",
                    *(["obs/object_state"] if self.obs_mode == "state" else []))
            loaded = [load_demo(f, self.path, name, keys) for name in demos]
            for name, demo in zip(demos, loaded):
                n = len(demo["actions"])
                for key in (*keys, *self._obs_keys()):
                    length = len(demo[key]) if key in demo else len(f["data"][name][key])
                    if length != n:
                        raise DatasetError(
                            f"{self.path}: demo {name!r} key {key!r} has {length} steps, actions have {n}")
            self.demos = demos
            self._images = {f"{cam}_image": self._read_frames(f, f"obs/{cam}_image") for cam in self.cameras}
        self._build(loaded)

    def _read_frames(self, f, key):
        """All selected demos' frames of one camera read straight into one (N, H, W, 3) uint8 array (no second copy)."""
        groups = [f["data"][name] for name in self.demos]
        shapes = {g.name: g[key].shape[1:] for g in groups}
        if len(set(shapes.values())) > 1:
            raise DatasetError(f"{self.path}: key {key!r} has different frame shapes across demos: {shapes}")
        lengths = [len(g[key]) for g in groups]
        out = np.empty((sum(lengths), *next(iter(shapes.values()))), dtype=np.uint8)
        start = 0
        for g, n in zip(groups, lengths):
            try:
                g[key].read_direct(out, dest_sel=np.s_[start:start + n])  # no per-demo copy: peak = frames once
            except OSError as e:
                raise DatasetError(f"{self.path}: demo {g.name.split('/')[-1]!r} key {key!r} cannot be read "
                                   f"(truncated?): {e}") from None
            start += n
        return out

    def _build(self, loaded):
        """Concatenate the demos into flat per-step arrays and the per-item index windows."""
        lengths = np.array([len(d["actions"]) for d in loaded])
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        obs_offsets = np.arange(-self.n_obs_steps + 1, 1)  # frames t-n_obs+1..t
        future_offsets = np.arange(self.horizon)  # a_t..a_{t+H_a-1}
        label_offsets = np.arange(1, self.contact_future_window + 1)  # contact_{t+1..t+K_f}
        cat = np.concatenate

        self._action = cat([action8_to_action10(d["actions"]) for d in loaded]).astype(np.float32)  # (N, 10)
        if self.gripper_levels:  # commanded widths as the task's declared levels (e.g. open / closed)
            self._action[:, -1] = snap_to_levels(self._action[:, -1], self.gripper_levels)
        held = (self.task.gripper_held_below, self.task.gripper_held_above) if self.task is not None else (None, 0.0)
        self._proprio = cat([proprio_from_env(d["obs/tcp_pose"], d["obs/gripper_width"], self.gripper_obs, *held)
                             for d in loaded])  # (N, 10) or (N, 9)
        self._wrench = cat([d["obs/wrench"] for d in loaded]).astype(np.float32)  # (N, 6)
        self._wrench_hist = cat([wrench_history(d["obs/wrench"], self.wrench_window)
                                 for d in loaded]).astype(np.float32)  # (N, H_w, 6)
        self._observations = {"wrench_hist": self._wrench_hist, "proprio": self._proprio}
        if self.obs_mode == "state":
            self._observations["object_state"] = cat([d["obs/object_state"] for d in loaded]).astype(np.float32)
        else:
            self._observations.update(self._images)
        del self._images
        self._contact = cat([d["labels/contact"] for d in loaded]).astype(np.int64)
        self._phase = cat([d["labels/phase"] for d in loaded]).astype(np.int64)
        if "teacher_targets" in self.fields:  # delta_xi*_{t,k} (N, K, 6), from the one task declaration
            self._teacher_targets = np.stack([self.task.teacher_targets(w) for w in self._wrench]).astype(np.float32)
        history_offsets = np.arange(-self.action_history + 1, 1)  # a_{t-n_hist+1..t}
        contact_target, phase_target, obs_index, action_index, history_index, action_is_pad, index = ([] for _ in range(7))
        for k, (d, start, n) in enumerate(zip(loaded, starts, lengths)):
            contact = np.asarray(d["labels/contact"]).astype(bool)
            contact_target.append(contact[_window_index(n, label_offsets)].any(1))
            phase_target.append(np.asarray(d["labels/phase"])[np.minimum(np.arange(n) + self.phase_offset, n - 1)])
            obs_index.append(start + _window_index(n, obs_offsets))
            action_index.append(start + _window_index(n, future_offsets))
            history_index.append(start + _window_index(n, history_offsets))
            action_is_pad.append(np.arange(n)[:, None] + future_offsets[None, :] >= n)
            index.append(np.stack([np.full(n, k), np.arange(n)], 1))
        self._contact_target = cat(contact_target).astype(np.float32)  # y_t^c
        self._phase_target = cat(phase_target).astype(np.int64)  # y_t^phase
        self._obs_index = cat(obs_index)  # (N, n_obs)
        self._action_index = cat(action_index)  # (N, H_a)
        self._history_index = cat(history_index)  # (N, n_hist)
        self._action_is_pad = cat(action_is_pad)  # (N, H_a)
        self.index = cat(index)  # (N, 2): demo position in self.demos, t
        self.lengths = dict(zip(self.demos, lengths.tolist()))

    # --------------------------------------------------------------- interface
    def __len__(self):
        return len(self.index)

    def __getitem__(self, i):
        obs_idx, act_idx = self._obs_index[i], self._action_index[i]
        t = torch.from_numpy
        sample = {
            "obs": {key: t(value[obs_idx]) for key, value in self._observations.items()},
            "action": t(self._action[act_idx]),
            "action_is_pad": t(self._action_is_pad[i].copy()),
        }
        if "wrench_future" in self.fields:
            sample["wrench_future"] = t(self._wrench[act_idx])
        if "labels" in self.fields:
            sample["contact"], sample["phase"] = torch.tensor(self._contact[i]), torch.tensor(self._phase[i])
        if "label_targets" in self.fields:
            sample["contact_target"] = torch.tensor(self._contact_target[i])
            sample["phase_target"] = torch.tensor(self._phase_target[i])
        if "teacher_targets" in self.fields:
            sample["teacher_targets"] = t(self._teacher_targets[i])
        if "action_history" in self.fields:
            sample["action_history"] = t(self._action[self._history_index[i]])
        if self.height_jitter:
            self._shift_heights(sample)
        return sample

    def _shift_heights(self, sample):
        """Every absolute height of one sample raised by one offset from U(-h, h) (PolicyConfig.height_jitter): the
        TCP's z in s_t (proprio[..., 2]) and in the absolute action targets (action[..., 2], action_history), and
        the task's object heights (TaskSpec.object_height_dims of object_state). Forces, labels and everything
        relative stay as they are. Drawn from torch's generator, which training seeds and resumes. In place: every
        tensor of a sample is a fresh copy (fancy indexing), none a view of the dataset's arrays."""
        offset = float((torch.rand(()) * 2 - 1) * self.height_jitter)
        shift_heights(sample["obs"], offset, self.task.object_height_dims if self.task is not None else ())
        for key in ("action", "action_history"):
            if key in sample:
                sample[key][..., Z] += offset

    def shapes(self):
        """Per-step observation shapes for Policy(config, shapes)."""
        return {key: tuple(value.shape[1:]) for key, value in self._observations.items()}

    def stats(self):
        """Per-step arrays over all steps of the selected demos, for fitting the normalizer: key -> (N, dim)."""
        out = {"action": self._action.copy(), "proprio": self._proprio.copy(), "wrench": self._wrench.copy()}
        if self.obs_mode == "state":
            out["object_state"] = self._observations["object_state"].copy()
        return out

    def __repr__(self):
        return (f"SequenceDataset({self.path.name}, task={self.task.name!r}, obs_mode={self.obs_mode!r}, "
                f"{len(self.demos)} demos, {len(self)} samples)")
