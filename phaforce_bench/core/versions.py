"""Which records compare: a run record's task and executor versions, and the older executor versions whose records
a method's trials still equal (the runner's folder check and the tables' merge both ask here)."""

from phaforce_bench.core.registry import method_class
from phaforce_bench.lib.version import recorded_version

# Executor versions after which only a residual corrector's behaviour changed (Policy.residual_corrector): the
# records of the other methods (DP, DP force-concat, RDP, PhaForce w/o Fast) count as the newer version's.
# 2 -> 3: the pose a residual corrector is shown (core/executor.py).
RESIDUAL_ONLY_EXECUTOR_CHANGES = {"2": "3"}


def comparable_versions(run, key):
    """The versions a run record's trials are comparable under: its recorded_version, and for a method without a
    residual corrector the executor versions that followed it changing only residual correctors (RESIDUAL_ONLY_...)."""
    version = recorded_version(run, key)
    versions = {version}
    while key == "executor_version" and version in RESIDUAL_ONLY_EXECUTOR_CHANGES and not _residual(run.get("method")):
        version = RESIDUAL_ONLY_EXECUTOR_CHANGES[version]
        versions.add(version)
    return versions


def _residual(method):
    """Whether `method` corrects by residual twists; True (nothing carries over) for a method not registered here."""
    try:
        return bool(method_class(method).residual_corrector)
    except (ValueError, KeyError, TypeError):
        return True
