"""`phaforce-bench diag mechanisms`: a method's own modules measured on the held-out demonstrations of its run (the
validation demos of the run's 90/10 split, which it never trained on).

    phaforce-bench diag mechanisms --run runs/phaforce_usb --data data/usb.hdf5 [--out results/phaforce/mechanisms_usb.json]
    phaforce-bench diag mechanisms --table results/phaforce/mechanisms_*.json     # the Markdown table of earlier ones

One verb, not one per method: the run's policy says what is measured. PhaForce and its variants (any subclass of
PhaForcePolicy): CAP's anticipation, Fast against its teacher, Slow's force path (phaforce_mechanisms.py). RDP: its
tokenizer's reconstruction and the actions' move under another episode's wrench (rdp_mechanisms.py). Any other
method is refused, naming it. --table tells the two kinds of measurement apart by the keys they hold, so one
command tabulates either kind (one kind at a time: their columns differ).
"""

import shlex

# a key that only one kind of measurement writes -> the module that made it (and tabulates it)
KINDS = {"contact_auc_future": "phaforce_mechanisms", "recon_pos_mm": "rdp_mechanisms"}


def add_arguments(p):
    p.add_argument("--run", help="the run folder (holding policy.pt) of a PhaForce-family or RDP run")
    p.add_argument("--data", help="the demonstrations HDF5 the run was trained on (its held-out split is measured)")
    p.add_argument("--out", help="also write the measurements as JSON (written, then renamed)")
    p.add_argument("--table", nargs="+", metavar="JSON",
                   help="instead of measuring: the Markdown table of earlier --out files, one row each")


def _module(name):
    import importlib

    return importlib.import_module(f"phaforce_bench.app.diag.{name}")


def table(paths):
    """The Markdown table of mechanism JSONs of one kind (PhaForce's or RDP's)."""
    import json
    from pathlib import Path

    kinds = {}
    for path in paths:
        try:
            keys = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"--table {path}: not a readable mechanisms JSON ({e})") from None
        kind = next((m for key, m in KINDS.items() if key in keys), None)
        if kind is None:
            raise ValueError(f"--table {path}: not a mechanisms measurement (no {' or '.join(KINDS)})")
        kinds.setdefault(kind, []).append(path)
    if len(kinds) > 1:
        raise ValueError("--table: PhaForce and RDP measurements mixed (their columns differ): tabulate each kind "
                         "on its own")
    kind, = kinds
    return _module(kind).table(paths)


def _is_rdp(policy):
    """Whether `policy` is an RDP policy: an instance of the class the method registry names "rdp" (a subclass
    too), found as every plug-in method is, so the application does not import the baselines' package."""
    from phaforce_bench.core.registry import method_class, method_names

    return "rdp" in method_names() and isinstance(policy, method_class("rdp"))


def measure(run, data):
    """The measurements of the run folder `run` on the held-out demos of `data`, by the run's method."""
    from pathlib import Path

    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.methods.phaforce.modeling_phaforce import PhaForcePolicy

    checkpoint = Path(run) / "policy.pt"
    if not checkpoint.is_file():
        raise FileNotFoundError(f"--run {run}: no policy.pt in it (give the run folder `phaforce-bench train` wrote)")
    if not Path(data).is_file():
        raise FileNotFoundError(f"--data {data}: no such demonstrations file")
    policy, _ = load_policy(checkpoint)
    if isinstance(policy, PhaForcePolicy):
        kind = "phaforce_mechanisms"
    elif _is_rdp(policy):
        kind = "rdp_mechanisms"
    else:
        raise ValueError(f"--run {run}: a {policy.name} run; mechanisms measures PhaForce (and its variants) or RDP")
    return _module(kind).measure(policy, run, data)


def main(args):
    import json

    from phaforce_bench.lib.io import atomic_write_json, check_writable

    if args.table:
        if args.run or args.data or args.out:
            raise ValueError("--table tabulates earlier measurements: give it without --run, --data and --out")
        print(table(args.table))
        return
    if not args.run or not args.data:
        raise ValueError("give --run RUN and --data DATA (or --table JSON... for the table of earlier measurements)")
    if args.out:
        check_writable(args.out, "--out")
    out = measure(args.run, args.data)
    # the command that made the figures, in the record (as the evaluation records carry theirs)
    out["command"] = "phaforce-bench diag mechanisms " + " ".join(
        shlex.quote(a) for a in ["--run", args.run, "--data", args.data] + (["--out", args.out] if args.out else []))
    print(json.dumps(out, indent=1))
    if args.out:
        atomic_write_json(args.out, out)
