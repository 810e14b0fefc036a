"""The code version every record carries: `git describe` of the checkout, else the package version; and how a
record's task and executor versions are read."""

import functools
import subprocess
from pathlib import Path

from phaforce_bench import __version__


@functools.lru_cache(maxsize=None)
def code_version():
    """e.g. "0.1.0+efe3086-dirty" in a checkout (commit, and -dirty with uncommitted changes), "0.1.0" outside."""
    try:
        described = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--abbrev=7"], cwd=Path(__file__).resolve().parent,
            capture_output=True, text=True, timeout=5,
        )
        commit = described.stdout.strip() if described.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return f"{__version__}+{commit}" if commit else __version__


def recorded_version(run, key):
    """A run record's `key` ("task_version" or "executor_version") as a string; "1" in records written before the
    field existed."""
    return str(run.get(key, "1"))
