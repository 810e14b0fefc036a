#!/usr/bin/env python
"""A PhaForce checkpoint evaluated with another out-of-contact leak lambda of the Fast offset integrator
(core/fast.py; the executor's default 0.995, a 200-step time constant) - issue 23's test of whether returning Fast's
held withdrawal sooner, once the contact is lost, keeps the wipe going on the raised board.

usage: python benchmarks/fast_leak_eval.py CHECKPOINT TASK LEAK OUT.jsonl [TRIALS=20] [SEED=1000]
"""

import sys


def main(checkpoint, task, leak, out, trials=20, seed=1000):
    import torch

    from phaforce_bench.app.evaluate import evaluate
    from phaforce_bench.core.executor import ExecutorConfig
    from phaforce_bench.core.policy import load_policy
    from phaforce_bench.core.registry import get_task

    torch.set_num_threads(1)
    policy, meta = load_policy(checkpoint)
    result = evaluate(policy, get_task(task), trials=trials, seed=seed, executor_config=ExecutorConfig(leak=leak),
                      jsonl=out, checkpoint=checkpoint, meta=meta, log=lambda *a: None)
    print(f"{task}, leak {leak:g}: success {result['success_rate']:.0%}, mean F_n "
          f"{result['metrics'].get('mean_normal_force', float('nan')):.1f} N; records in {out}")


if __name__ == "__main__":
    if len(sys.argv) < 5:
        raise SystemExit(__doc__)
    a = sys.argv[1:]
    main(a[0], a[1], float(a[2]), a[3], *(int(x) for x in a[4:6]))
