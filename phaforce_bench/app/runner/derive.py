"""A method variant derived from another method's finished run (Policy.derived_from / Policy.derive):

    python -m phaforce_bench.app.runner.derive phaforce_wo_fast runs/phaforce_usb runs/phaforce_wo_fast_usb
"""

import sys
from pathlib import Path

from phaforce_bench.core.policy import load_policy, save_policy
from phaforce_bench.core.registry import method_class


def derive_run(method, src, dst):
    """Write dst/policy.pt (and dst/done) as `method` derived from the finished run in src; returns its path."""
    cls = method_class(method)
    if not cls.derived_from:
        raise ValueError(f"{method!r} is trained, not derived from another method's run")
    src, dst = Path(src), Path(dst)
    policy, meta = load_policy(src / "policy.pt", method=cls.derived_from)
    stages = [s.name for s in policy.training_stages()]
    if meta.get("stages_completed") != stages:
        raise ValueError(f"{src / 'policy.pt'}: its training has not finished (stages completed: "
                         f"{meta.get('stages_completed')} of {stages}); derive from a finished run")
    derived = cls.derive(policy)
    dst.mkdir(parents=True, exist_ok=True)
    meta = {**meta, "derived_from": str(src / "policy.pt"),
            "stages_completed": [s.name for s in derived.training_stages()]}
    save_policy(derived, dst / "policy.pt", meta)
    (dst / "done").touch()
    return dst / "policy.pt"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 3:
        raise SystemExit(__doc__)
    print(f"wrote {derive_run(*argv)}")


if __name__ == "__main__":
    main()
