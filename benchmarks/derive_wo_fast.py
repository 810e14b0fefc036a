"""PhaForce (w/o Fast) from a trained PhaForce run: the same CAP and Slow, no corrector (see
phaforce_bench.phaforce.modeling_phaforce.without_fast for why this equals training it).

    python benchmarks/derive_wo_fast.py runs/phaforce_usb runs/phaforce_wo_fast_usb
"""

import sys
from pathlib import Path

from phaforce_bench.phaforce.modeling_phaforce import without_fast
from phaforce_bench.policy import load_policy, save_policy


def main(src, dst):
    src, dst = Path(src), Path(dst)
    policy, meta = load_policy(src / "policy.pt")
    if "fast" not in meta.get("stages_completed", []):
        raise SystemExit(f"{src}/policy.pt: its training has not finished (stages completed: "
                         f"{meta.get('stages_completed')}); derive from a finished run")
    dst.mkdir(parents=True, exist_ok=True)
    meta = {**meta, "derived_from": str(src / "policy.pt"), "stages_completed": ["cap", "slow"]}
    save_policy(without_fast(policy), dst / "policy.pt", meta)
    (dst / "done").touch()
    print(f"wrote {dst / 'policy.pt'} (phaforce_wo_fast, from {src / 'policy.pt'})")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
