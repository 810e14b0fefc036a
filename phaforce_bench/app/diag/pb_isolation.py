"""Where does the phase belief cost PhaForce? PhaForce w/o PB (the uniform 1/K everywhere) beat the full
method on usb and wiping; the belief enters twice -- the Slow head gates g^head = sigmoid(MLP(p_t)) and the
Fast route / teacher mix sum_k p_t^(k) B_k -- and this diagnostic separates the two.

Both runs share CAP bit for bit (stage 1 does not depend on the belief setting; checked here), and the Fast
stage trains on CAP and the demonstrations only (h_t^slow is the demos' own actions), so the Slow planner of
one run and the Fast corrector of the other compose into a policy either run could have trained:

    slow=learned, fast=uniform : PhaForce's gated Slow + w/o PB's corrector, routed with 1/K
    slow=uniform, fast=learned : w/o PB's Slow (uniform gates) + PhaForce's corrector, routed with p_t

--fast-scale S adds PhaForce itself with its routed residual delta_xi_t multiplied by S at test time: the uniform
belief also shrinks the correction (each channel gets 1/K of c_t for each phase allowing it, and the teacher mix is
1/K of each teacher), so S = 1/K asks whether the smaller correction, rather than the lost phase information, is
what helps.

Each is evaluated on the same 20 seeds as the registered methods (records results/diagnostics/eval_<variant>_<task>.jsonl,
compared by `phaforce-bench diag paired archive/protocol_v2/per_method/phaforce diagnostics/<variant> --results
results`); RUNS holds phaforce_<task>/ and phaforce_wo_pb_<task>/. The table reads the registered methods' records
from --results (default: protocol v2's, results/archive/protocol_v2/per_method) and the variants' from --records:

    phaforce-bench diag pb-isolation --task usb [--runs runs] [--seeds 1000-1019]
    phaforce-bench diag pb-isolation --task wipe-id wipe-ood
    phaforce-bench diag pb-isolation --table usb wipe-id wipe-ood     # the Markdown table of the records
"""

import json
from pathlib import Path

import torch

from phaforce_bench.app.diag.probe import add_env_argument, add_out_argument, check_out, env_overrides, seed_list, \
    write_rows
from phaforce_bench.app.diag.rdp_held_wrench import add_records_argument, contiguous, trial_rows
from phaforce_bench.app.options import command_record
from phaforce_bench.methods.phaforce.modeling_phaforce import SLOW_MODULES, PhaForcePolicy

VARIANTS = {"slow_learned_fast_uniform": ("learned", "uniform"), "slow_uniform_fast_learned": ("uniform", "learned"),
            "slow_learned_fast_learned": ("learned", "learned")}  # the last rebuilds PhaForce: a check of the split
SOURCE = {"learned": "phaforce", "uniform": "phaforce_wo_pb"}


def add_arguments(p):
    p.add_argument("--task", nargs="+", metavar="TASK", help="evaluate the variants on these tasks")
    p.add_argument("--table", nargs="+", metavar="TASK", help="instead, print the Markdown table of the records "
                                                              "of these tasks (registered methods and variants)")
    p.add_argument("--runs", default="runs", metavar="DIR", help="where phaforce_<task>/ and phaforce_wo_pb_<task>/ "
                                                                 "are (default runs)")
    p.add_argument("--results", default="results/archive/protocol_v2/per_method", metavar="DIR",
                   help="--table: the registered methods' records (default results/archive/protocol_v2/per_method)")
    p.add_argument("--seeds", type=seed_list, default=seed_list("1000-1019"), metavar="SEEDS",
                   help="a range of seeds, e.g. 1000-1019 (the default)")
    p.add_argument("--variants", nargs="*", default=list(VARIANTS)[:2], choices=list(VARIANTS))
    p.add_argument("--fast-scale", type=float, help="also PhaForce with delta_xi_t scaled by this at test time")
    add_records_argument(p)
    add_env_argument(p)
    add_out_argument(p)


class PhaForceSplitBelief(PhaForcePolicy):
    """PhaForce whose Slow gates and Fast route each take the learned p_t or the uniform 1/K."""

    name = "phaforce_split_belief"

    def __init__(self, config, shapes, task, slow_belief, fast_belief, fast_scale=1.0):
        super().__init__(config, shapes, task)
        self.slow_belief, self.fast_belief, self.fast_scale = slow_belief, fast_belief, fast_scale
        self._belief_mode = slow_belief

    def phase_belief(self, phase_logits):
        if self._belief_mode == "uniform":
            return torch.full_like(phase_logits, 1.0 / phase_logits.shape[-1])
        return torch.softmax(phase_logits, dim=-1)

    def encode_obs(self, obs):
        self._belief_mode = self.slow_belief
        return super().encode_obs(obs)

    def correct(self, obs, slow_action, chunk_index, chunk):
        self._belief_mode = self.fast_belief
        out = super().correct(obs, slow_action, chunk_index, chunk)
        if out.delta_xi is not None:
            out.delta_xi = self.fast_scale * out.delta_xi
        return out


def compose(demo_task, slow_belief, fast_belief, runs=Path("runs"), fast_scale=1.0):
    """The Slow modules of the `slow_belief` run and the Fast corrector of the `fast_belief` run, on their shared CAP;
    (policy, {belief: the checkpoint it came from})."""
    from phaforce_bench.core.policy import load_policy

    paths = {b: Path(runs) / f"{SOURCE[b]}_{demo_task}" / "policy.pt" for b in (slow_belief, fast_belief)}
    loaded = {b: load_policy(p)[0] for b, p in paths.items()}
    slow_src, fast_src = loaded[slow_belief], loaded[fast_belief]
    a, b = slow_src.state_dict(), fast_src.state_dict()
    for key in a:
        if key.startswith(("cap.", "normalizer.")) and not torch.equal(a[key], b[key]):
            raise ValueError(f"{paths[slow_belief]} and {paths[fast_belief]} differ in {key}: not the same CAP")
    config = type(slow_src.config).from_dict({**slow_src.config.to_dict(), "phase_belief": "learned"})
    policy = PhaForceSplitBelief(config, slow_src.shapes, slow_src.task, slow_belief, fast_belief, fast_scale)
    state = {k: (b[k] if k.startswith("fast.") else a[k]) for k in a}
    assert all(k.startswith(("cap.", "normalizer.", "fast.", *(m + "." for m in SLOW_MODULES))) for k in state), \
        "a module neither Slow, Fast nor CAP"
    policy.load_state_dict(state, strict=True)
    return policy.eval().optimize_for_inference(), {k: str(v) for k, v in paths.items()}


def table(tasks, results="results/archive/protocol_v2/per_method", records="results/diagnostics"):
    """Successes of 20 per (Slow belief, Fast belief) on each task, from the registered methods' records (in
    `results`) and the variants' (in `records`); "-" where a record is missing."""
    results, records = Path(results), Path(records)
    rows = [("learned", "learned", "phaforce", results / "eval_phaforce_{t}.summary.json"),
            ("learned", "uniform", "", records / "eval_slow_learned_fast_uniform_{t}.summary.json"),
            ("uniform", "learned", "", records / "eval_slow_uniform_fast_learned_{t}.summary.json"),
            ("uniform", "uniform", "phaforce_wo_pb", results / "eval_phaforce_wo_pb_{t}.summary.json")]
    for f in sorted(records.glob("eval_fast_scaled_*_*.summary.json")):
        scale = f.name[len("eval_fast_scaled_"):].split("_")[0]
        if not any(r[2] == f"x{scale}" for r in rows):
            rows.append(("learned", f"learned, delta_xi x {scale}", f"x{scale}",
                         records / f"eval_fast_scaled_{scale}_{{t}}.summary.json"))
    lines = ["| Slow gates' belief | Fast route's belief | " + " | ".join(tasks) + " |", "|---|---|" + "---|" * len(tasks)]
    for slow, fast, name, pattern in rows:
        cells = []
        for t in tasks:
            path = Path(str(pattern).format(t=t))
            if path.exists():
                r = json.loads(path.read_text())["results"]
                cells.append(f"{r['successes']}/{r['trials']}")
            else:
                cells.append("-")
        label = {"phaforce": " (PhaForce)", "phaforce_wo_pb": " (w/o PB)"}.get(name, "")
        lines.append(f"| {slow} | {fast}{label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(args):
    if bool(args.task) == bool(args.table):
        raise ValueError("give either --task TASK ... (evaluate the variants) or --table TASK ... (print their table)")
    if args.table:
        print(table(args.table, args.results, args.records))
        return
    from phaforce_bench.app.evaluate import evaluate, summary_path
    from phaforce_bench.core.registry import get_task

    seed, trials = contiguous(args.seeds)
    check_out(args)
    env = env_overrides(args)
    variants = {v: VARIANTS[v] + (1.0,) for v in args.variants}
    if args.fast_scale is not None:
        variants[f"fast_scaled_{args.fast_scale:g}"] = ("learned", "learned", args.fast_scale)
    rows = []
    for name in args.task:
        spec = get_task(name)
        for variant, (slow_belief, fast_belief, scale) in variants.items():
            jsonl = Path(args.records) / f"eval_{variant}_{name}.jsonl"
            if summary_path(jsonl).exists():
                print(f"{summary_path(jsonl)} exists: skipped")
            else:
                policy, sources = compose(spec.demo_task, slow_belief, fast_belief, runs=args.runs, fast_scale=scale)
                header = {**{k: v for k, v in command_record(None).items() if k != "results"}, "variant": variant,
                          "fast_scale": scale, "slow_from": sources[slow_belief], "fast_from": sources[fast_belief]}
                summary = evaluate(policy, spec, trials=trials, seed=seed, jsonl=jsonl, header=header,
                                   meta={"profile": "cpu", "train_task": spec.demo_task, **header}, env_overrides=env)
                print(f"{variant} on {name}: {summary['successes']}/{trials} -> {jsonl}")
            rows += [{"task": name, "variant": variant, **r} for r in trial_rows(jsonl)]
    write_rows(args, rows)
