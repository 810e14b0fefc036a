"""The paper's Fig. "force" for one episode: contact probability p_t^c, the phase belief p_t (stacked), F_z over
time, and the ground-truth phase (the task's labeller on the executed episode) underneath.

    phaforce-bench plot --checkpoint runs/phaforce_usb/policy.pt --task usb --seed 3 --out fig.png
"""

import numpy as np

from phaforce_bench.lib.constants import CONTROL_FREQ


def save_figure(fig, out, dpi):
    """Write a matplotlib figure to `out` (format by its extension), creating its folder; written, then renamed, so a
    kill mid-write leaves no truncated image. Closes the figure."""
    import os
    from pathlib import Path

    import matplotlib.pyplot as plt

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")  # the suffix tells matplotlib the format
    try:
        fig.savefig(partial, dpi=dpi)
        os.replace(partial, out)
    finally:
        partial.unlink(missing_ok=True)
        plt.close(fig)


def episode_traces(policy, spec, seed, executor_config=None, max_steps=None):
    """Run one episode and return its per-step traces: t (s), contact_prob (T,), phase_belief (T, K), fz (T,),
    phase (T,) ground truth, success, termination_reason."""
    from phaforce_bench.core.executor import run_episode

    if not policy.has_corrector:
        raise ValueError(f"{policy.name} has no contact-aware phase predictor (it reports no p_t^c or phase belief): "
                         f"nothing to plot; use a phaforce checkpoint")
    env = spec.make_env(policy.config.obs_mode)
    try:
        episode, records = run_episode(env, spec, policy, seed, executor_config, max_steps=max_steps)
    finally:
        env.close()
    n = episode.length
    beliefs = records["phase_belief"][:n]
    if any(b is None for b in beliefs):
        raise ValueError(f"{policy.name} reports no phase belief at some steps (only methods with a contact-aware "
                         f"phase predictor do): nothing to plot")
    _, phase = spec.labeller(episode.signals, episode.geometry)
    return {"t": np.arange(n) / CONTROL_FREQ, "contact_prob": np.asarray(records["contact_prob"][:n], float),
            "phase_belief": np.stack(beliefs), "fz": episode.signals["wrench"][:n, 2], "phase": np.asarray(phase),
            "success": bool(episode.success), "termination_reason": episode.termination_reason}


def plot_episode(traces, spec, out, title=""):
    """Write the figure (PNG/PDF by the extension of `out`)."""
    import matplotlib

    matplotlib.use("Agg")  # headless
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    t, k = traces["t"], spec.num_phases
    colors = plt.get_cmap("tab10").colors[:k]
    fig, axes = plt.subplots(4, 1, figsize=(8, 6.5), sharex=True, gridspec_kw={"height_ratios": [1, 1.3, 1.3, 0.35]})
    axes[0].plot(t, traces["contact_prob"], color="k", lw=1.2)
    axes[0].set_ylabel("$p_t^c$")
    axes[0].set_ylim(-0.05, 1.05)
    axes[1].stackplot(t, traces["phase_belief"].T, colors=colors, labels=spec.phase_names, lw=0)
    axes[1].set_ylabel("phase belief $\\mathbf{p}_t$")
    axes[1].set_ylim(0, 1)
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    axes[2].plot(t, traces["fz"], color="tab:red", lw=1.0)
    axes[2].axhline(0, color="0.7", lw=0.6)
    axes[2].set_ylabel("$F_z$ (N)")
    axes[3].imshow(traces["phase"][None], aspect="auto", cmap=ListedColormap(colors), vmin=-0.5, vmax=k - 0.5,
                   extent=(t[0], t[-1] + 1 / CONTROL_FREQ, 0, 1), interpolation="nearest")
    axes[3].set_yticks([])
    axes[3].set_ylabel("true\nphase", rotation=0, ha="right", va="center")
    axes[3].set_xlabel("time (s)")
    outcome = "success" if traces["success"] else f"failure ({traces['termination_reason']})"
    fig.suptitle(f"{title} {outcome}".strip(), fontsize=10)
    fig.tight_layout()
    save_figure(fig, out, dpi=120)


def _bar_edge(values, task, wilson, seeds):
    """An error bar's end: one training run's Wilson bound, else (several training seeds) their extreme SR."""
    value = values.get(f"{task}_{wilson}")
    return values.get(f"{task}_{seeds}", np.nan) if value is None else value


def plot_success_rates(table, out, title="Success rate per task (95 % Wilson interval; several training seeds: their "
                                         "mean and range)"):
    """Grouped bars of a tables.main_table: one group per task, one bar per method with a row of numbers, each
    with its Wilson interval as the error bar, or over several training seeds their mean with the range (min-max).
    Methods without any evaluated task are left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from phaforce_bench.reporting.tables import TASK_LABELS, TASKS, method_label

    rows = [v for v in table.values if any(f"{t}_sr" in v for t in TASKS)]
    if not rows:
        raise ValueError("no evaluated method in the table: nothing to plot")
    tasks = [t for t in TASKS if any(f"{t}_sr" in v for v in rows)]
    width = 0.8 / len(rows)
    fig, ax = plt.subplots(figsize=(max(4.5, 1.6 + 0.25 * len(rows) * len(tasks)), 3.4))
    for i, v in enumerate(rows):
        x = np.arange(len(tasks)) + (i - (len(rows) - 1) / 2) * width
        sr = np.array([v.get(f"{t}_sr", np.nan) for t in tasks], float)
        lo = sr - np.array([_bar_edge(v, t, "sr_lo", "sr_min") for t in tasks], float)
        hi = np.array([_bar_edge(v, t, "sr_hi", "sr_max") for t in tasks], float) - sr
        ax.bar(x, np.nan_to_num(sr), width, yerr=np.nan_to_num(np.stack([lo, hi])), capsize=2,
               label=method_label(v["method"]))
    ax.set_xticks(np.arange(len(tasks)), [TASK_LABELS[t] for t in tasks])
    ax.set_ylim(0, 100)
    ax.set_ylabel("success rate (%)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=2, frameon=False)
    fig.tight_layout()
    save_figure(fig, out, dpi=150)


def plot_force_histograms(by_method, task, out, name="normal_force", limit=60.0):
    """Per method, the distribution of F_n over the wiping steps of all its trials on `task` (the summaries'
    histograms, each normalised to a fraction of its steps), with the paper's 12 N target and 25 N over-pressure
    line. by_method: method -> eval results dict (its "histograms")."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from phaforce_bench.reporting.tables import TASK_LABELS, method_label

    have = {m: r["histograms"][name] for m, r in by_method.items() if name in r.get("histograms", {})}
    if not have:
        raise ValueError(f"no record of {task!r} holds a {name!r} histogram (evaluated before they were recorded?)")
    fig, ax = plt.subplots(figsize=(5.2, 3.0))
    for method, h in have.items():
        edges, counts = np.asarray(h["edges"], float), np.asarray(h["counts"], float)
        if counts.sum() == 0:
            continue
        edges = np.minimum(edges, limit + 1)  # the open last bin drawn as one bin past the limit
        ax.stairs(counts / counts.sum(), edges, label=method_label(method), linewidth=1.4)
    ax.axvline(12.0, color="k", linestyle=":", linewidth=1, label="F_n* = 12 N")
    ax.axvline(25.0, color="r", linestyle="--", linewidth=1, label="over-pressure 25 N")
    ax.set_xlim(0, limit + 1)
    ax.set_xlabel("F_n while wiping (N)")
    ax.set_ylabel("fraction of wiping steps")
    ax.set_title(f"{TASK_LABELS.get(task, task)}: normal force", fontsize=9)
    ax.legend(fontsize=7, frameon=False)
    fig.tight_layout()
    save_figure(fig, out, dpi=150)


def plot_sweep(table, param, out):
    """A sweep's curves (tables.sweep_table): success rate with its Wilson band against the parameter, per
    method, and the mean F_n beside it where the task records one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from phaforce_bench.reporting.tables import method_label

    values = [float(h.split("=", 1)[1]) for h in table.header[1:]]
    has_force = any(v.get(f"mean_normal_force@{x:g}") is not None for v in table.values for x in values)
    fig, axes = plt.subplots(1, 2 if has_force else 1, figsize=(8.4 if has_force else 4.6, 3.0), squeeze=False)
    for v in table.values:
        get = lambda key: np.array([v.get(f"{key}@{x:g}", np.nan) if v.get(f"{key}@{x:g}") is not None
                                    else np.nan for x in values], float)
        line = axes[0, 0].plot(values, get("sr"), marker="o", label=method_label(v["method"]))[0]
        axes[0, 0].fill_between(values, get("sr_lo"), get("sr_hi"), color=line.get_color(), alpha=0.15)
        if has_force:
            axes[0, 1].plot(values, get("mean_normal_force"), marker="o", color=line.get_color())
    axes[0, 0].set(xlabel=param, ylabel="success rate (%)", ylim=(0, 100))
    axes[0, 0].legend(fontsize=7, frameon=False)
    if has_force:
        axes[0, 1].axhline(12.0, color="k", linestyle=":", linewidth=1)
        axes[0, 1].set(xlabel=param, ylabel="mean F_n while wiping (N)")
    fig.suptitle(table.caption, fontsize=8)
    fig.tight_layout()
    save_figure(fig, out, dpi=150)
