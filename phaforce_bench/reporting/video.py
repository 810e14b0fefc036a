"""Rollout videos: the three cameras side by side, with the phase and the force drawn under them.

    frames = annotated_frames(images, phase_names, fz, belief_names=None, fps=24)
    write_video("trial0.mp4", frames, fps=24)         # .mp4 (imageio's ffmpeg) or .gif

Under the images a band shows the time, the labelled phase (the task's labeller on the executed episode), the
phase the policy believed (PhaForce's argmax p_t, where it has one) and F_n = -F_z with a bar (the paper's
convention: pressing reads F_z < 0), red above the 25 N over-pressure line.
"""

import os
from pathlib import Path

import numpy as np

VIDEO_SUFFIXES = (".mp4", ".gif")  # what write_video writes
BAND = 34  # px under the images
OVER_PRESSURE = 25.0  # N, the paper's line
BAR_FULL_SCALE = 40.0  # N at the bar's full length


def annotated_frames(images, phase_names, fz, belief_names=None, fps=24):
    """images: {camera: (T, H, W, 3) uint8}; phase_names / belief_names: T names; fz: (T,) N -> T frames."""
    from PIL import Image, ImageDraw

    cams = list(images)
    if not cams:
        raise ValueError("no camera images to make a video of (evaluate with cameras on)")
    n = min(len(images[c]) for c in cams)
    if len(phase_names) < n or len(fz) < n:
        raise ValueError(f"{n} frames but {len(phase_names)} phase labels and {len(fz)} force samples")
    frames = []
    for t in range(n):
        row = np.concatenate([np.asarray(images[c][t], dtype=np.uint8) for c in cams], axis=1)
        h, w = row.shape[:2]
        canvas = Image.new("RGB", (w, h + BAND), (20, 20, 24))
        canvas.paste(Image.fromarray(row), (0, 0))
        draw = ImageDraw.Draw(canvas)
        fn = -float(fz[t])
        text = f"t {t / fps:5.2f} s  phase {phase_names[t]}"
        if belief_names is not None:
            text += f"  belief {belief_names[t]}"
        draw.text((4, h + 2), text, fill=(230, 230, 230))
        draw.text((4, h + 18), f"F_n {fn:5.1f} N", fill=(230, 230, 230))
        x0, x1 = 80, w - 6
        length = int((x1 - x0) * min(max(fn, 0.0), BAR_FULL_SCALE) / BAR_FULL_SCALE)
        draw.rectangle((x0, h + 20, x0 + length, h + 29), fill=(220, 60, 50) if fn > OVER_PRESSURE else (80, 170, 90))
        line = x0 + int((x1 - x0) * OVER_PRESSURE / BAR_FULL_SCALE)
        draw.line((line, h + 18, line, h + 31), fill=(220, 60, 50))
        frames.append(np.asarray(canvas))
    return frames


def check_video_path(path, name="video"):
    """A ValueError naming `name` where `path` does not end in a suffix write_video writes (VIDEO_SUFFIXES)."""
    if Path(path).suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"{name} {path}: expected a file ending in {' or '.join(VIDEO_SUFFIXES)}")


def write_video(path, frames, fps):
    """frames -> .mp4 (H.264 through imageio's ffmpeg) or .gif; a clear error where the codec is missing."""
    import imageio.v2 as imageio

    check_video_path(path)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")  # the suffix tells imageio the format
    try:
        if path.suffix.lower() == ".gif":
            imageio.mimsave(partial, list(frames), duration=1000.0 / fps)  # ms per frame (pillow's GIF writer)
        else:
            imageio.mimsave(partial, list(frames), fps=fps, macro_block_size=1)
        os.replace(partial, path)  # write, then rename: a kill mid-encoding leaves no truncated video
    except (ValueError, ImportError, RuntimeError) as e:
        partial.unlink(missing_ok=True)
        raise ValueError(f"cannot write video {path}: {e} (a .gif needs no extra codec)") from None
