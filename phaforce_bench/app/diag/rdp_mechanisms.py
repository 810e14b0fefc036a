"""RDP's tokenizer measured on held-out demonstrations (the validation demos of the run's own 90/10 split): does it
reconstruct chunks, and does its decoder use the force it is given? Run by `phaforce-bench diag mechanisms`
(mechanisms.py) for an RDP run.

Reconstruction: each held-out chunk is encoded (posterior mean) and decoded with its own recorded wrench; the
error of the decoded chunk in millimetres (TCP position), degrees (TCP rotation) and millimetres of gripper width.
Reactivity: the same latents decoded with the wrench of a chunk of *another* held-out episode (a fixed random
pairing); how far the decoded actions move (mm, degrees), over all chunks and over chunks where the two wrenches
differ by more than 5 N. If the decoder ignored force this would be ~0; the reconstruction error is its scale.
"""

import json
from pathlib import Path

import numpy as np
import torch

from phaforce_bench.core.data import SequenceDataset, split_demos
from phaforce_bench.lib.geometry import rot6d_to_mat

CONTACT_CHANGE_N = 5.0  # chunks whose wrench swap changes the force by more than this (mean |F| difference)


def pose_distance(a, b):
    """Real 10-D actions (..., 10) -> (position mm, rotation degrees, width mm) distances per step."""
    pos = 1000 * np.linalg.norm(a[..., :3] - b[..., :3], axis=-1)
    ra, rb = rot6d_to_mat(a[..., 3:9].reshape(-1, 6)), rot6d_to_mat(b[..., 3:9].reshape(-1, 6))
    cos = (np.einsum("nij,nij->n", ra, rb) - 1) / 2  # trace(Ra^T Rb) = 1 + 2 cos(angle)
    rot = np.degrees(np.arccos(np.clip(cos, -1, 1))).reshape(pos.shape)
    return pos, rot, 1000 * np.abs(a[..., 9] - b[..., 9])


@torch.no_grad()
def measure(policy, run, data, seed=0):
    """The measurements of `policy` (loaded from the run folder `run`) on the held-out demos of `data`, as a dict."""
    c = policy.config
    _, val = split_demos(data, val_fraction=0.1, seed=c.seed)  # the run's own split (phaforce_bench.app.train)
    if len(val) < 2:  # the swap needs a chunk of another held-out episode
        raise ValueError(f"--data {data}: the run's held-out split holds {len(val)} demonstration(s); the wrench swap "
                         f"pairs chunks of two held-out episodes (10 % are held out: 15 or more demos give two)")
    dataset = SequenceDataset(data, task=policy.task, obs_mode=c.obs_mode, cameras=c.cameras, n_obs_steps=1,
                              horizon=c.horizon, wrench_window=c.wrench_window, gripper_obs=c.gripper_obs, demos=val,
                              fields=("wrench_future",))
    batch = torch.utils.data.default_collate([dataset[i] for i in range(len(dataset))])
    actions, wrench, pad = batch["action"], batch["wrench_future"], batch["action_is_pad"].numpy()
    demo = dataset.index[:, 0]
    # pair each chunk with a chunk of another held-out episode (a fixed random draw)
    rng = np.random.default_rng(seed)
    other = np.array([rng.choice(np.flatnonzero(demo != d)) for d in demo])
    latent = policy.encode_chunk(actions)
    recon = policy.decode_chunk(latent, wrench).double().numpy()
    swapped = policy.decode_chunk(latent, wrench[other]).double().numpy()
    truth = actions.double().numpy()
    keep = ~pad  # steps past an episode's end repeat its last action: not counted
    err = pose_distance(recon, truth)
    move = pose_distance(swapped, recon)
    force_change = (wrench[other, :, :3] - wrench[:, :, :3]).norm(dim=-1).mean(1).numpy() > CONTACT_CHANGE_N
    contact_keep = keep & force_change[:, None]
    out = {"run": str(run), "data": str(data), "method": policy.name, "task": policy.task.name,
           "held_out_demos": len(val), "chunks": int(len(truth)),
           "recon_pos_mm": float(err[0][keep].mean()), "recon_rot_deg": float(err[1][keep].mean()),
           "recon_width_mm": float(err[2][keep].mean()),
           "recon_pos_mm_p95": float(np.percentile(err[0][keep], 95)),
           "swap_pos_mm": float(move[0][keep].mean()), "swap_rot_deg": float(move[1][keep].mean()),
           "swap_width_mm": float(move[2][keep].mean()),
           "force_changed_chunks": int(force_change.sum()),
           "swap_pos_mm_force_changed": float(move[0][contact_keep].mean()) if contact_keep.any() else None,
           "swap_rot_deg_force_changed": float(move[1][contact_keep].mean()) if contact_keep.any() else None,
           "latent_numbers": int(latent[0].numel()), "chunk_numbers": int(actions[0].numel())}
    return out


def table(paths):
    """One Markdown row per mechanisms JSON."""
    rows = ["| task | held-out chunks | reconstruction: position / rotation / width | wrench of another episode: "
            "actions move (all chunks) | (chunks whose force differs > 5 N) |", "|---|---|---|---|---|"]
    for path in paths:
        d = json.loads(Path(path).read_text())
        changed = (f"{d['swap_pos_mm_force_changed']:.1f} mm / {d['swap_rot_deg_force_changed']:.2f} deg "
                   f"({d['force_changed_chunks']})" if d["swap_pos_mm_force_changed"] is not None else "-")
        rows.append(f"| {d['task']} | {d['chunks']} ({d['held_out_demos']} demos) | {d['recon_pos_mm']:.1f} mm / "
                    f"{d['recon_rot_deg']:.2f} deg / {d['recon_width_mm']:.1f} mm | {d['swap_pos_mm']:.1f} mm / "
                    f"{d['swap_rot_deg']:.2f} deg / {d['swap_width_mm']:.1f} mm | {changed} |")
    return "\n".join(rows)
