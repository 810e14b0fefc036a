"""`python -m phaforce_bench ...` is `phaforce-bench ...` (the runner starts its jobs this way).

Guarded: a process that `eval --workers` spawns imports this module again as `__mp_main__`, and must not run the
command a second time."""

import sys

from phaforce_bench.app.cli import main

if __name__ == "__main__":
    sys.exit(main())
