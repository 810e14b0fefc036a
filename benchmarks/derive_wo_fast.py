"""PhaForce (w/o Fast) from a trained PhaForce run: the same CAP and Slow, no corrector (see
phaforce_bench.methods.phaforce.modeling_phaforce.without_fast for why this equals training it).

    python benchmarks/derive_wo_fast.py runs/phaforce_usb runs/phaforce_wo_fast_usb

(the generic form, for any method that declares `derived_from`: python -m phaforce_bench.app.runner.derive)
"""

import sys

from phaforce_bench.app.runner.derive import derive_run

if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    print(f"wrote {derive_run('phaforce_wo_fast', *sys.argv[1:])} (phaforce_wo_fast, from {sys.argv[1]})")
