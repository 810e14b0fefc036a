"""train_state.pt: everything a resumed run needs to continue bit-for-bit, read with clear errors."""

import dataclasses
import io
import json
from pathlib import Path

import torch

from phaforce_bench.lib.io import atomic_write_bytes

STATE_FORMAT = "phaforce-bench/train-state-v2"
# A resumed run may extend or re-space the run; any other change would silently break reproducibility.
RESUMABLE_CHANGES = ("train_steps", "checkpoint_every", "keep_checkpoints")


def config_dict(config):
    return json.loads(json.dumps(config.to_dict()))  # tuples -> lists, as stored


def write_train_state(path, state):
    buf = io.BytesIO()
    torch.save({"format": STATE_FORMAT, **state}, buf)
    atomic_write_bytes(path, buf.getvalue())


def read_train_state(path, policy, config):
    """The saved training state; clear errors for a missing, corrupt, foreign or incompatible one."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no training state to resume from; start a new run without --resume")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated archive, garbage, foreign pickles
        raise ValueError(f"{path}: corrupt or unreadable training state ({e}); delete it to start over, "
                         f"or choose another --out") from None
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
        raise ValueError(f"{path}: not a phaforce-bench training state (expected format {STATE_FORMAT!r})")
    if state["method"] != policy.name:
        raise ValueError(f"{path}: a {state['method']!r} run, cannot resume it with {policy.name!r}")
    # A field added to the config after the run started (ADDED_LATER) was, at its default, the behaviour then.
    added = {f.name: f.default for f in dataclasses.fields(config) if f.metadata.get("added_later")}
    saved, now = {**json.loads(json.dumps(added)), **state["config"]}, config_dict(config)
    changed = sorted(k for k in set(saved) | set(now) if k not in RESUMABLE_CHANGES and saved.get(k) != now.get(k))
    if changed:
        diff = ", ".join(f"{k}: {saved.get(k)!r} -> {now.get(k)!r}" for k in changed)
        raise ValueError(f"{path}: the run was started with another config ({diff}); only "
                         f"{', '.join(RESUMABLE_CHANGES)} may change on resume")
    return state


def load_weights(module, weights, path):
    try:
        module.load_state_dict(weights, strict=True)
    except RuntimeError as e:
        raise ValueError(f"{path}: weights do not match this {module.name!r} network: {e}") from None
