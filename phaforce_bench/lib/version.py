"""The code version every record carries: `git describe` of the checkout, else the package version; and how a
record's task and executor versions are read."""

import functools
import subprocess
from pathlib import Path

from phaforce_bench import __version__


# What a run's results do not depend on: a run writes its records under results/ of the checkout, and documentation
# changes along with it; neither makes the code "-dirty".
NOT_CODE = (":(exclude)results", ":(exclude)docs", ":(exclude)*.md")


def _git(*args, cwd):
    done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=5)
    return done.stdout.strip() if done.returncode == 0 else None


def describe_checkout(path):
    """"efe3086" or "efe3086-dirty" for the git checkout holding `path` (-dirty: tracked code differs from the
    commit; results, docs and Markdown files do not count), None outside a checkout."""
    try:
        root = _git("rev-parse", "--show-toplevel", cwd=path)
        commit = _git("describe", "--always", "--abbrev=7", cwd=path) if root else None
        if not commit:
            return None
        changed = _git("status", "--porcelain", "--untracked-files=no", "--", ".", *NOT_CODE, cwd=root)
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("-dirty" if changed else "")


@functools.lru_cache(maxsize=None)
def code_version():
    """e.g. "0.1.0+efe3086-dirty" in a checkout (describe_checkout), "0.1.0" outside."""
    commit = describe_checkout(Path(__file__).resolve().parent)
    return f"{__version__}+{commit}" if commit else __version__


def recorded_version(run, key):
    """A run record's `key` ("task_version" or "executor_version") as a string; "1" in records written before the
    field existed."""
    return str(run.get(key, "1"))
