"""The one checkpoint format of every method: a single file that carries config, shapes, normalizer and weights.

Saved with torch.save as a plain dict of tensors and JSON-like values, and loaded with
`torch.load(weights_only=True)`, which refuses to execute code from the file: a checkpoint downloaded
from someone else's leaderboard entry is safe to open. Written atomically (write, then rename).
"""

import io

import torch

from phaforce_bench.lib.io import atomic_write_bytes
from phaforce_bench.core.registry import method_class

FORMAT = "phaforce-bench/policy-v2"  # v2: records the task the policy was trained for
# The payload's keys and their types (read_checkpoint checks them, naming the first that is wrong).
PAYLOAD_KEYS = {"method": str, "config": dict, "shapes": dict, "task": (dict, type(None)), "state_dict": dict,
                "meta": dict}


def save_policy(policy, path, meta=None):
    """Write policy (config, shapes, state_dict incl. normalizer) to one file, atomically."""
    payload = {
        "format": FORMAT,
        "method": policy.name,
        "config": policy.config.to_dict(),
        "shapes": {k: list(v) for k, v in policy.shapes.items()},
        "task": policy.task.signature() if policy.task is not None else None,
        "state_dict": policy.state_dict(),
        "meta": dict(meta or {}),
    }
    buf = io.BytesIO()
    torch.save(payload, buf)
    atomic_write_bytes(path, buf.getvalue())


def read_checkpoint(path):
    """The checkpoint's payload dict; clear errors for a missing, corrupt or foreign file."""
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such checkpoint") from None
    except Exception as e:  # unpickling errors, truncated zip archives, foreign objects
        raise ValueError(f"{path}: not a readable phaforce-bench checkpoint (corrupt or unsafe?): {e}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else None
        hint = " (an older checkpoint format: retrain with this version)" if str(found).startswith("phaforce-bench/") else ""
        raise ValueError(f"{path}: not a phaforce-bench checkpoint (expected format {FORMAT!r}, found {found!r}){hint}")
    for key, kind in PAYLOAD_KEYS.items():  # what save_policy writes: a file with the format and less is broken
        if not isinstance(payload.get(key), kind):
            got = "missing" if key not in payload else f"a {type(payload[key]).__name__}"
            names = " or ".join(k.__name__ if k is not type(None) else "null" for k in
                                (kind if isinstance(kind, tuple) else (kind,)))
            raise ValueError(f"{path}: a {FORMAT} checkpoint whose {key!r} is {got}; expected {names} "
                             f"(not written by save_policy: damaged or hand-made?)")
    return payload


def load_policy(path, method=None, task=None):
    """Rebuild the policy saved at `path`, for the task it was trained for or for `task`.

    method: refuse a checkpoint of another method. task: a TaskSpec (or registered name) to run the
    policy on; refused unless its phases and subspaces match the training task's (Wipe-OOD may run a
    Wipe-ID policy). Without `task`, the training task is looked up by name in the registry.
    """
    from phaforce_bench.core.registry import get_task

    payload = read_checkpoint(path)
    if method is not None and payload["method"] != method:
        raise ValueError(f"{path}: a {payload['method']!r} checkpoint, expected {method!r}")
    trained = payload.get("task")
    spec = get_task(task) if isinstance(task, str) else task
    if spec is None and trained is not None:
        spec = get_task(trained["name"])
    if spec is not None and trained is not None:
        try:
            spec.check_policy_task(trained)
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None
    cls = method_class(payload["method"])
    config = cls.config_class.from_dict(payload["config"])
    policy = cls(config, {k: tuple(v) for k, v in payload["shapes"].items()}, spec)
    try:
        policy.load_state_dict(payload["state_dict"], strict=True)
    except RuntimeError as e:
        raise ValueError(f"{path}: weights do not match the {payload['method']!r} network: {e}") from None
    policy.eval().optimize_for_inference()
    return policy, payload.get("meta", {})
