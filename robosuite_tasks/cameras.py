"""Camera placement and the fast offscreen-render settings used on CPU machines."""

import mujoco
import numpy as np

from phaforce_bench.geometry import mat_to_quat

# Public camera names -> MJCF camera names. `wrist` is robosuite's eye_in_hand camera at the flange.
CAMERA_MJCF_NAMES = {"wrist": "robot0_eye_in_hand", "left": "left", "right": "right"}
DEFAULT_CAMERAS = ("wrist", "left", "right")
DEFAULT_CAMERA_SIZE = 84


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


def apply_fast_render_settings(render_context):
    """Shadows and reflections off: on a software (llvmpipe) renderer they dominate a frame's cost."""
    scn = render_context.scn
    scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    scn.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
