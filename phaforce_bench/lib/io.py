"""Crash-safe file output: write to a temporary file beside the target, then rename over it.

A killed run therefore leaves either the previous file or the new one, never a half-written one.
"""

import json
import os
import tempfile
from pathlib import Path


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data: bytes):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        # mkstemp makes the file 0600; the result gets the mode any other output gets (0644 under umask 022), so a
        # results folder shared with a group stays readable by it
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str):
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path, obj):
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def check_writable(path, what="output"):
    """ValueError naming `what` and `path` unless a file can be written there (checked before any work).

    The nearest existing ancestor must be a directory in which a file can be created (a probe file is
    made and removed: permission bits alone say nothing for root or a read-only mount), and `path`
    itself must not be a directory.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"cannot write {what} {path}: it is a directory (give a file name)")
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"cannot write {what} {path}: {ancestor} is a file, not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=ancestor, prefix=".phaforce-write-probe.")
    except OSError as e:
        raise ValueError(f"cannot write {what} {path}: {ancestor} is not writable ({e.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return path
