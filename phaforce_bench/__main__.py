"""`python -m phaforce_bench ...` is `phaforce-bench ...` (the runner starts its jobs this way)."""

import sys

from phaforce_bench.app.cli import main

sys.exit(main())
