"""The module paths of phaforce-bench 0.1.0 before the layer packages, kept importable for a release.

`import phaforce_bench.registry` (an outside plug-in written against the flat layout) gets the module
phaforce_bench.core.registry itself, the same object, with a DeprecationWarning naming the new path.
"""

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

# old top-level name under phaforce_bench -> its package now (submodules follow: policy.base -> core.policy.base)
MOVED = {
    **{m: "lib" for m in ("spec", "geometry", "constants", "io", "checks", "stats", "version", "machine", "refs")},
    **{m: "core" for m in ("registry", "nn", "policy", "training", "data", "dataset", "executor", "rollout", "expert",
                           "fast", "teacher_replay", "figures")},
    **{m: "reporting" for m in ("tables", "leaderboard", "plots", "video", "paper_results")},
    **{m: "app" for m in ("cli", "collect", "train", "evaluate", "validity", "perf", "runner")},
    "phaforce": "methods",
}


def new_name(old):
    """"phaforce_bench.policy.base" -> "phaforce_bench.core.policy.base"; None for a name that did not move."""
    parts = old.split(".")
    if len(parts) < 2 or parts[0] != "phaforce_bench" or parts[1] not in MOVED:
        return None
    return ".".join(["phaforce_bench", MOVED[parts[1]], *parts[1:]])


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname, path=None, target=None):
        new = new_name(fullname)
        if new is None or importlib.util.find_spec(new) is None:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        return None

    def exec_module(self, module):
        new = new_name(module.__name__)
        warnings.warn(f"{module.__name__} moved to {new} (phaforce-bench's layer packages); the old name goes away "
                      f"in a later release", DeprecationWarning, stacklevel=2)
        # the import system hands back whatever sys.modules holds after exec: the real module, not a copy
        sys.modules[module.__name__] = importlib.import_module(new)


def install():
    if not any(isinstance(f, _Alias) for f in sys.meta_path):
        sys.meta_path.insert(0, _Alias())  # before the path finder, which would load a second copy of a submodule
