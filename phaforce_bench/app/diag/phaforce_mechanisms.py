"""PhaForce's modules (and its variants') measured on held-out demonstrations, the validation demos of the run's own
90/10 split, which it never trained on: does CAP anticipate, does Fast reproduce its teacher? Run by
`phaforce-bench diag mechanisms` (mechanisms.py) for a PhaForce run.

CAP: contact AUC of p_t^c against the future label y_t^c (OR over the next K_f steps, what it is trained on)
and against the current contact label; phase accuracy of argmax p_t against phase_{t+delta} and against the
current phase. Fast: the mean L1 error of delta_xi_t against the teacher target delta_xi*_t (both with CAP's
own p_t^c, p_t, as in training), relative to the mean L1 size of the target (1.0 = no better than predicting
zero), over all steps and over the steps where the target is not ~0; in RESIDUAL_SCALE units (corrector.py); and
Fast's wrench gain: with CAP's outputs held, the whole wrench history of a routed channel shifted by +-5 N (or
+-0.25 N m), the change of delta_xi_t in that channel over the teacher's change (1.0 = Fast follows the wrench as its
teacher does; near 0 = it predicts its target from other inputs, which need not mean at test what they meant in the
demonstrations, e.g. the plan-to-TCP gap).
Slow: is the force path used? The clipped alpha, the injected share alpha p^c |Delta_perp| / |v_t| of the fused
token on contact and free-space steps, and the mean head gate g^head per true phase.
"""

import json
from pathlib import Path

import numpy as np
import torch

from phaforce_bench.core.data import SequenceDataset, split_demos
from phaforce_bench.lib.spec import CHANNELS
from phaforce_bench.methods.phaforce.corrector import RESIDUAL_SCALE, mixed_teacher, route
from phaforce_bench.methods.phaforce.fusion import ALPHA_MAX, ALPHA_MIN, orthogonal_residual


WRENCH_SHIFT = (5.0,) * 3 + (0.25,) * 3  # N, N m: the probe's shift of one wrench channel's whole history


def wrench_gains(policy, wrench_raw, proprio, proprio_raw, history, p_c, belief):
    """Per routed channel c: (sum of Fast's change of delta_xi_c, sum of the teacher's) when the wrench history's
    channel c moves by +-WRENCH_SHIFT[c], with CAP's p_c, belief held. -> {c: (fast (), teacher ())}."""
    masks = policy.subspace_masks
    routed = (belief @ masks) * p_c[:, None]  # (B, 6)
    out = {}
    for ch in np.flatnonzero(masks.sum(0).numpy() > 0):
        changes = []
        for sign in (1.0, -1.0):
            w = wrench_raw.clone()
            w[..., ch] += sign * WRENCH_SHIFT[ch]
            wrench = policy.normalizer.normalize("wrench", w)
            cr = policy.channel_residual(wrench, proprio, proprio_raw, history, p_c, belief)
            teacher = torch.as_tensor(np.stack([policy.task.teacher_targets(x) for x in w[:, -1].double().numpy()]),
                                      dtype=torch.float32)
            changes.append((route(cr, belief, p_c, masks)[:, ch], mixed_teacher(teacher, belief, p_c)[:, ch]))
        keep = routed[:, ch] > 0.5
        (fast_up, teacher_up), (fast_down, teacher_down) = changes
        out[int(ch)] = (float((fast_up - fast_down)[keep].sum()), float((teacher_up - teacher_down)[keep].sum()))
    return out


def auc(scores, labels):
    """Area under the ROC curve (the Mann-Whitney statistic, ties counted half); NaN with one class only."""
    scores, labels = np.asarray(scores, float), np.asarray(labels, bool)
    pos, neg = labels.sum(), (~labels).sum()
    if not pos or not neg:
        return float("nan")
    order = np.argsort(scores, kind="mergesort")
    ranks = np.empty(len(scores))
    s = scores[order]
    i = 0
    while i < len(s):  # average ranks over ties
        j = i
        while j + 1 < len(s) and s[j + 1] == s[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2 + 1
        i = j + 1
    return float((ranks[labels].sum() - pos * (pos + 1) / 2) / (pos * neg))


@torch.no_grad()
def measure(policy, run, data):
    """The measurements of `policy` (loaded from the run folder `run`) on the held-out demos of `data`, as a dict."""
    c = policy.config
    _, val = split_demos(data, val_fraction=0.1, seed=c.seed)  # the run's own split (phaforce_bench.app.train)
    opts = type(policy).dataset_options(c)
    dataset = SequenceDataset(data, task=policy.task, obs_mode=c.obs_mode, cameras=c.cameras, n_obs_steps=1,
                              horizon=c.horizon, wrench_window=c.wrench_window, gripper_obs=c.gripper_obs, demos=val,
                              **{**opts, "fields": tuple(opts["fields"]) + ("labels",)})
    loader = torch.utils.data.DataLoader(dataset, batch_size=512, shuffle=False)
    rows = {k: [] for k in ("p_c", "belief", "contact", "contact_target", "phase", "phase_target", "err", "target",
                            "share", "gates")}
    alpha = float(policy.fusion.alpha.clamp(ALPHA_MIN, ALPHA_MAX))
    wrench_sums = {}  # routed channel -> [Fast's summed change, the teacher's]
    for batch in loader:
        obs = batch["obs"]
        visual, wrench, proprio = policy._frames(obs)
        p_c, belief = policy.contact_and_phase(visual, wrench, proprio)
        for key in ("contact", "contact_target", "phase", "phase_target"):
            rows[key].append(batch[key].numpy())
        rows["p_c"].append(p_c.numpy())
        rows["belief"].append(belief.numpy())
        v = policy.visual_proj(policy.visual_encoder(visual))
        delta = policy.fusion.cross_attention(v, policy.force_encoder(wrench)[0], belief)
        injected = delta if c.fusion == "attention" else alpha * p_c[:, None] * orthogonal_residual(delta, v)
        rows["share"].append((injected.norm(dim=-1) / v.norm(dim=-1)).numpy())
        rows["gates"].append(policy.fusion.head_gates(belief).numpy())
        if policy.fast is not None:
            cr = policy.channel_residual(wrench, proprio, obs["proprio"][:, 0], batch["action_history"], p_c, belief)
            delta_xi = route(cr, belief, p_c, policy.subspace_masks)
            target = mixed_teacher(batch["teacher_targets"], belief, p_c)
            rows["err"].append(((delta_xi - target) / RESIDUAL_SCALE).abs().numpy())
            rows["target"].append((target / RESIDUAL_SCALE).abs().numpy())
            gains = wrench_gains(policy, obs["wrench_hist"].flatten(0, 1), proprio, obs["proprio"][:, 0],
                                 batch["action_history"], p_c, belief)
            for ch, (fast_change, teacher_change) in gains.items():
                sums = wrench_sums.setdefault(ch, [0.0, 0.0])
                sums[0] += fast_change
                sums[1] += teacher_change
    r = {k: np.concatenate(v) for k, v in rows.items() if v}
    pred = r["belief"].argmax(1)
    out = {"run": str(run), "data": str(data), "method": policy.name, "task": policy.task.name,
           "held_out_demos": len(val), "steps": int(len(r["p_c"])),
           "contact_rate_future": float(r["contact_target"].mean()), "contact_rate_current": float(r["contact"].mean()),
           "contact_auc_future": auc(r["p_c"], r["contact_target"]), "contact_auc_current": auc(r["p_c"], r["contact"]),
           "phase_acc_future": float((pred == r["phase_target"]).mean()),
           "phase_acc_current": float((pred == r["phase"]).mean()),
           "phase_acc_by_phase_future": {name: float((pred[r["phase_target"] == k] == k).mean())
                                         for k, name in enumerate(policy.task.phase_names)
                                         if (r["phase_target"] == k).any()},
           "alpha": alpha,
           "injected_share_contact": float(r["share"][r["contact"] == 1].mean()) if (r["contact"] == 1).any() else None,
           "injected_share_free": float(r["share"][r["contact"] == 0].mean()) if (r["contact"] == 0).any() else None,
           "head_gates_by_phase": {name: [round(float(g), 3) for g in r["gates"][r["phase"] == k].mean(0)]
                                   for k, name in enumerate(policy.task.phase_names) if (r["phase"] == k).any()}}
    if "err" in r:
        err, target = r["err"].sum(1), r["target"].sum(1)
        active = target > 0.05  # the target is at least 5 % of one residual unit
        out.update({"fast_rel_l1": float(err.mean() / max(target.mean(), 1e-12)),
                    "fast_rel_l1_active": float(err[active].mean() / max(target[active].mean(), 1e-12))
                    if active.any() else float("nan"),
                    "fast_active_fraction": float(active.mean()),
                    "fast_target_mean_units": float(target.mean()),
                    "fast_wrench_gain": {CHANNELS[ch]: round(f / t, 4) if t else float("nan")
                                         for ch, (f, t) in sorted(wrench_sums.items())}})
    return out


def table(paths):
    """One Markdown row per mechanisms JSON."""
    rows = ["| task | held-out steps | contact AUC: future / current label | phase accuracy: future / current "
            "| Fast rel. L1 (all / active steps) | Fast wrench gain | alpha "
            "| injected share ‖v' - v‖ / ‖v‖: contact / free |",
            "|---|---|---|---|---|---|---|---|"]
    for path in paths:
        d = json.loads(Path(path).read_text())
        fast = (f"{d['fast_rel_l1']:.3f} / {d['fast_rel_l1_active']:.3f}" if "fast_rel_l1" in d else "no Fast")
        gain = ", ".join(f"{c} {g:.2f}" for c, g in d.get("fast_wrench_gain", {}).items()) or "-"
        rows.append(f"| {d['task']} | {d['steps']} ({d['held_out_demos']} demos) | {d['contact_auc_future']:.3f} / "
                    f"{d['contact_auc_current']:.3f} | {d['phase_acc_future']:.3f} / {d['phase_acc_current']:.3f} | "
                    f"{fast} | {gain} | {d['alpha']:.2f} | {d['injected_share_contact']:.2f} / "
                    f"{d['injected_share_free']:.2f} |")
    return "\n".join(rows)
