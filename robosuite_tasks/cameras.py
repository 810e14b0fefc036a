"""Camera placement and the fast offscreen-render settings used on CPU machines."""

import mujoco
import numpy as np

from phaforce_bench.lib.checks import check_int
from phaforce_bench.lib.constants import DEFAULT_CAMERAS  # noqa: F401  (re-exported: the public names, in order)
from phaforce_bench.lib.geometry import mat_to_quat

# Public camera names -> MJCF camera names. `wrist` is robosuite's eye_in_hand camera at the flange.
CAMERA_MJCF_NAMES = {"wrist": "robot0_eye_in_hand", "left": "left", "right": "right"}
DEFAULT_CAMERA_SIZE = 84
MIN_CAMERA_SIZE = 8  # px


def look_at_quat(pos, target, up=(0.0, 0.0, 1.0)):
    """MuJoCo (w x y z) orientation of a camera at `pos` looking at `target`, image-up toward `up`.

    A MuJoCo camera looks along its -z axis with +y up in the image.
    """
    pos, target, up = (np.asarray(v, dtype=np.float64) for v in (pos, target, up))
    z = pos - target
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    q = mat_to_quat(np.stack((x, y, z), axis=1))  # xyzw
    return q[[3, 0, 1, 2]]


def validate_camera_names(camera_names):
    """Tuple of public camera names; ValueError naming any unknown one and the allowed set."""
    if isinstance(camera_names, str):
        camera_names = (camera_names,)
    camera_names = tuple(camera_names or ())
    unknown = [c for c in camera_names if c not in CAMERA_MJCF_NAMES]
    if unknown:
        raise ValueError(f"unknown camera name(s) {unknown}: expected a subset of {sorted(CAMERA_MJCF_NAMES)}")
    if len(set(camera_names)) != len(camera_names):
        raise ValueError(f"camera_names={camera_names}: each camera may appear once")
    return camera_names


def camera_sizes(cameras, camera_size=None, camera_heights=None, camera_widths=None):
    """{camera: (height, width)} from `camera_size` and robosuite's `camera_heights` / `camera_widths`.

    camera_size: an int (height = width) or (height, width), shared by every camera; default 84.
    camera_heights, camera_widths: robosuite's form, an int or one int per camera; each defaults to
    camera_size. Given together with camera_size, they must agree (a ValueError says where not).
    """
    if camera_size is None:
        base = (DEFAULT_CAMERA_SIZE, DEFAULT_CAMERA_SIZE)
    else:
        pair = (camera_size, camera_size) if isinstance(camera_size, (int, np.integer)) else tuple(camera_size)
        if len(pair) != 2:
            raise ValueError(f"camera_size={camera_size!r}: expected an int or (height, width) of at least "
                             f"{MIN_CAMERA_SIZE} px")
        base = tuple(check_int("camera_size", v, lo=MIN_CAMERA_SIZE) for v in pair)
    per_dim = []
    for dim, (name, value) in enumerate((("camera_heights", camera_heights), ("camera_widths", camera_widths))):
        if value is None:
            per_dim.append([base[dim]] * len(cameras))
            continue
        values = [value] * len(cameras) if isinstance(value, (int, np.integer)) else list(value)
        if cameras and len(values) != len(cameras):
            raise ValueError(f"{name}={value!r}: expected an int or one value per camera of {list(cameras)}")
        values = [check_int(name, v, lo=MIN_CAMERA_SIZE) for v in values]
        if camera_size is not None and any(v != base[dim] for v in values):
            raise ValueError(f"{name}={value!r} conflicts with camera_size={camera_size!r} "
                             f"({'height' if dim == 0 else 'width'} {base[dim]} px): give one of them, or equal values")
        per_dim.append(values)
    return {cam: (h, w) for cam, h, w in zip(cameras, *per_dim)}


def apply_fast_render_settings(render_context):
    """Shadows and reflections off: on a software (llvmpipe) renderer they dominate a frame's cost."""
    scn = render_context.scn
    scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    scn.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
