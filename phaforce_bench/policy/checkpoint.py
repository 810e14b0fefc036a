"""The one checkpoint format of every method: a single file that carries config, shapes, normalizer and weights.

Saved with torch.save as a plain dict of tensors and JSON-like values, and loaded with
`torch.load(weights_only=True)`, which refuses to execute code from the file: a checkpoint downloaded
from someone else's leaderboard entry is safe to open. Written atomically (write, then rename).
"""

import io

import torch

from phaforce_bench.io import atomic_write_bytes
from phaforce_bench.registry import method_class

FORMAT = "phaforce-bench/policy-v1"


def save_policy(policy, path, meta=None):
    """Write policy (config, shapes, state_dict incl. normalizer) to one file, atomically."""
    payload = {
        "format": FORMAT,
        "method": policy.name,
        "config": policy.config.to_dict(),
        "shapes": {k: list(v) for k, v in policy.shapes.items()},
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
        raise ValueError(f"{path}: not a phaforce-bench checkpoint (expected format {FORMAT!r})")
    return payload


def load_policy(path, method=None):
    """Rebuild the policy saved at `path`; with `method`, refuse a checkpoint of another method."""
    payload = read_checkpoint(path)
    if method is not None and payload["method"] != method:
        raise ValueError(f"{path}: a {payload['method']!r} checkpoint, expected {method!r}")
    cls = method_class(payload["method"])
    config = cls.config_class.from_dict(payload["config"])
    policy = cls(config, {k: tuple(v) for k, v in payload["shapes"].items()})
    try:
        policy.load_state_dict(payload["state_dict"], strict=True)
    except RuntimeError as e:
        raise ValueError(f"{path}: weights do not match the {payload['method']!r} network: {e}") from None
    policy.eval().optimize_for_inference()
    return policy, payload.get("meta", {})
