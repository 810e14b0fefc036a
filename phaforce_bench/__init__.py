"""phaforce-bench: force-aware, contact-rich manipulation benchmark on robosuite (the PhaForce study).

The layers, top to bottom (tests/test_architecture.py holds them): app (the CLI verbs, the runner, the diagnostics),
reporting (tables, leaderboard, plots), the plug-ins (robosuite_tasks; baselines and methods/phaforce), core (the
registry, networks, policies, training, executor) and lib (task declarations, geometry, io, statistics).
"""

__version__ = "0.1.0"

from phaforce_bench.lib import moved as _moved  # noqa: E402  (the 0.1.0 flat module names, deprecated)

_moved.install()
