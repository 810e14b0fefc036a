"""How strong a Fast correction this simulation's contact wants: the expert's demonstrations of the task's training
task replayed on the task's env with its physical-prior teachers as the Fast corrector, scaled by each factor
(1 = the paper's gains, alpha_xyz = 5e-5 m/N and alpha_rpy = 3e-2 rad/(N m) per control step). The teacher
calibration for this simulation, measured beside the paper's gains rather than changed silently
(core.teacher_replay.teacher_gain_figures; the validity check `phaforce-bench validity` runs scale 1).

    phaforce-bench diag teacher-gains --task wipe-ood --scales 0.25,0.5,1,2 --seeds 0-9
"""

import argparse
import sys

from phaforce_bench.app.diag.probe import add_out_argument, check_out, seed_list


def scale_list(text):
    """argparse type of --scales: "0.25,0.5,1", each a finite number > 0."""
    try:
        scales = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected factors like 0.25,0.5,1") from None
    if not scales or any(not 0 < s < float("inf") for s in scales):
        raise argparse.ArgumentTypeError(f"{text!r}: every factor must be a finite number > 0")
    return scales


def add_arguments(p):
    p.add_argument("--task", default="wipe-ood", help="the task replayed on; its training task's expert gives the "
                                                      "demonstrations (default wipe-ood: Wipe-ID's, on the raised "
                                                      "board)")
    p.add_argument("--scales", type=scale_list, default=scale_list("0.25,0.5,1,2"),
                   help="factors on every teacher's gains (default 0.25,0.5,1,2)")
    p.add_argument("--seeds", type=seed_list, default=seed_list("0-9"), help="demonstration seeds (default 0-9)")
    add_out_argument(p)


def main(args):
    from phaforce_bench.app.options import command_record, print_record
    from phaforce_bench.core.registry import get_task
    from phaforce_bench.core.teacher_replay import teacher_gain_figures

    check_out(args)
    spec = get_task(args.task)
    nominal = get_task(spec.demo_task)
    print(f"{spec.name}: {len(args.seeds)} {nominal.name} demonstrations, teachers x {args.scales} ...",
          file=sys.stderr)
    figures = teacher_gain_figures(nominal, spec, args.seeds, args.scales)
    metrics = [m for m in next(iter(figures.values())) if m != "success_rate"]
    lines = ["| teacher gains | SR | " + " | ".join(metrics) + " |", "|---" * (len(metrics) + 2) + "|"]
    for scale, fig in figures.items():
        lines.append(f"| x {scale:g} | {100 * fig['success_rate']:.0f} % | "
                     + " | ".join(f"{fig[m]:.3g}" for m in metrics) + " |")
    print_record(command_record({f"{s:g}": f for s, f in figures.items()}), "\n".join(lines), args.out)
