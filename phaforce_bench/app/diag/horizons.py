"""Each task's horizon against its expert (evaluation protocol v3): the expert's episode lengths over the
demonstration seeds, run past the horizon, and the horizon the headroom rule asks (at least twice the median and
1.3 times the longest demonstration, the expert's successful episodes within the horizon: a longer one is not a
demonstration, collect retries its seed; core.figures.headroom_horizon). The committed figures
(results/tasks/horizons.json) are what each TaskSpec's horizon is checked against (tests/test_task_declaration.py).

    phaforce-bench diag horizons --seeds 0-79 --out results/tasks/horizons.json
"""

import sys

from phaforce_bench.app.diag.probe import add_out_argument, check_out, seed_list


def add_arguments(p):
    p.add_argument("--tasks", nargs="+", help="default: every registered task")
    p.add_argument("--seeds", type=seed_list, default=seed_list("0-79"),
                   help="the demonstration seeds (default 0-79: the run profiles' 80 demonstrations)")
    add_out_argument(p)


def main(args):
    from phaforce_bench.app.options import command_record, print_record
    from phaforce_bench.core.figures import expert_lengths
    from phaforce_bench.core.registry import get_task, task_names
    from phaforce_bench.lib.constants import CONTROL_FREQ

    check_out(args)
    tasks = args.tasks or task_names()
    specs = [get_task(t) for t in tasks]  # an unknown name fails before any episode
    results = {}
    for spec in specs:
        print(f"{spec.name}: the expert on {len(args.seeds)} seeds ...", file=sys.stderr)
        results[spec.name] = expert_lengths(spec, args.seeds)
    lines = ["| task | expert successes | beyond the horizon | demonstrations' length min / median / max (steps) | "
             "horizon | headroom rule asks |", "|---|---|---|---|---|---|"]
    for name, r in results.items():
        lengths = f"{r['min']} / {r['median']:g} / {r['max']}" if "min" in r else "-"
        lines.append(f"| {name} | {r['successes']}/{r['episodes']} | {r['beyond_horizon']} | {lengths} | "
                     f"{r['horizon']} ({r['horizon'] / CONTROL_FREQ:g} s) | {r.get('headroom_horizon', '-')} |")
    print_record(command_record(results), "\n".join(lines), args.out)
