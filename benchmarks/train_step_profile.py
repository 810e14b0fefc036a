#!/usr/bin/env python
"""Where one training step of a method spends its time (issue 24): the batch, the forward pass, the backward pass,
the optimizer and the EMA update, timed apart over a number of steps on one torch thread, with the step's FLOP count
(torch.utils.flop_counter) and, with --ops, torch.profiler's table of the ops that take the time.

--variants base,im2col times the forward + backward of the same batches in one process, the variants interleaved so
that machine noise hits them alike: `im2col` runs every stride-1 convolution as one unfold + matmul (the U-Net's
and the TCN's), the alternative to PyTorch's CPU convolution that BENCHMARKS.md measures.

usage: python benchmarks/train_step_profile.py --method dp --data results/cpu/data/charger.hdf5 [--stage slow]
           [--profile cpu] [--steps 20] [--ops] [--variants base,im2col]
"""

import argparse
import time


def build(method, data, profile, stage_name):
    """(policy, stage name, loader iterator, config) of `method` on `data`, as train_method builds them."""
    import torch
    from torch.utils.data import DataLoader

    from phaforce_bench.app.train import build_training
    from phaforce_bench.core.training.schedule import ShuffleSampler

    policy, config, _, _, dataset, _ = build_training(method, data, profile=profile)
    policy.train()
    stages = [s.name for s in policy.training_stages()]
    stage = stage_name or ("slow" if "slow" in stages else stages[-1])
    if stage not in stages:
        raise SystemExit(f"--stage {stage!r}: {method} trains {stages}")
    policy.begin_stage(stage, dataset)
    torch.manual_seed(0)
    loader = DataLoader(dataset, batch_size=config.batch_size, sampler=ShuffleSampler(len(dataset), 0), drop_last=True)
    return policy, stage, iter(loader), config


def phases(policy, stage, batches, config, steps):
    """ms per step of each part of a training step (the loop's own order), and samples/s over them."""
    import torch

    from phaforce_bench.core.training.ema import EMA

    params = [p for p in policy.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=config.lr, betas=tuple(config.betas), weight_decay=config.weight_decay)
    ema = EMA(policy, power=config.ema_power, max_decay=config.ema_max_decay)
    spent = dict.fromkeys(("batch", "forward", "backward", "optimizer", "ema"), 0.0)
    for i in range(steps + 3):  # three warm-up steps
        t0 = time.perf_counter()
        batch = next(batches)
        t1 = time.perf_counter()
        loss, _ = policy.stage_loss(stage, batch)
        t2 = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        t3 = time.perf_counter()
        optimizer.step()
        t4 = time.perf_counter()
        ema.update(policy)
        t5 = time.perf_counter()
        if i >= 3:
            for key, seconds in zip(spent, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
                spent[key] += seconds
    total = sum(spent.values())
    return {k: 1000 * v / steps for k, v in spent.items()}, steps * config.batch_size / total


def flops_per_step(policy, stage, batch):
    from torch.utils.flop_counter import FlopCounterMode

    with FlopCounterMode(display=False) as counter:
        loss, _ = policy.stage_loss(stage, batch)
        loss.backward()
    policy.zero_grad(set_to_none=True)
    return counter.get_total_flops()


def im2col_forward(conv, x):
    """A stride-1 nn.Conv1d as unfold + one matmul (same parameters, same result to float rounding)."""
    import torch
    from torch.nn import functional as F

    (pad,), (k,), (d,) = conv.padding, conv.kernel_size, conv.dilation
    xp = F.pad(x, (pad, pad)) if pad else x
    steps = xp.shape[-1] - d * (k - 1)
    cols = torch.stack([xp[..., i * d:i * d + steps] for i in range(k)], -1)  # (B, C, T, k)
    cols = cols.permute(0, 2, 1, 3).reshape(x.shape[0] * steps, -1)
    weight = conv.weight.reshape(conv.out_channels, -1).t()
    out = cols @ weight if conv.bias is None else torch.addmm(conv.bias, cols, weight)
    return out.view(x.shape[0], steps, -1).transpose(1, 2)


def compare_variants(policy, stage, batches, variants, rounds=4):
    """min and mean-of-best-3 ms of forward + backward per variant over the same 4 batches, interleaved."""
    import torch

    library = torch.nn.Conv1d.forward
    batches = [next(batches) for _ in range(4)]
    times = {v: [] for v in variants}
    for _ in range(rounds):
        for variant in variants:
            def forward(conv, x, _variant=variant):
                if _variant == "im2col" and conv.stride == (1,) and conv.groups == 1 and not isinstance(conv.padding, str):
                    return im2col_forward(conv, x)
                return library(conv, x)
            torch.nn.Conv1d.forward = forward
            try:
                start = time.perf_counter()
                for batch in batches:
                    loss, _ = policy.stage_loss(stage, batch)
                    policy.zero_grad(set_to_none=True)
                    loss.backward()
                times[variant].append(1000 * (time.perf_counter() - start) / len(batches))
            finally:
                torch.nn.Conv1d.forward = library
    return {v: (min(t), sum(sorted(t)[:3]) / 3) for v, t in times.items()}


def main():
    import torch

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--method", required=True)
    p.add_argument("--data", required=True, help="a state-mode dataset (phaforce-bench collect)")
    p.add_argument("--stage", help="the training stage timed (default: DP's one, PhaForce's Slow)")
    p.add_argument("--profile", default="cpu")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--ops", action="store_true", help="also print torch.profiler's op table over 5 steps")
    p.add_argument("--variants", help="comma-separated: base, im2col (forward + backward only)")
    args = p.parse_args()
    torch.set_num_threads(1)
    policy, stage, batches, config = build(args.method, args.data, args.profile, args.stage)
    flops = flops_per_step(policy, stage, next(batches))
    ms, rate = phases(policy, stage, batches, config, args.steps)
    step_ms = sum(ms.values())
    print(f"{args.method} [{stage}], batch {config.batch_size}, {args.steps} steps, one thread: {rate:.0f} samples/s; "
          + ", ".join(f"{k} {v:.1f} ms" for k, v in ms.items())
          + f"; {flops / 1e9:.2f} GFLOP per step (forward + backward), {flops / 1e6 / step_ms:.1f} GFLOP/s")
    if args.variants:
        for variant, (best, mean3) in compare_variants(policy, stage, batches, args.variants.split(",")).items():
            print(f"  {variant}: forward + backward {mean3:.1f} ms (best {best:.1f})")
    if args.ops:
        from torch.profiler import ProfilerActivity, profile

        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for _ in range(5):
                loss, _ = policy.stage_loss(stage, next(batches))
                policy.zero_grad(set_to_none=True)
                loss.backward()
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))


if __name__ == "__main__":
    main()
