"""Three cameras (wrist, left, right), configurable size, right way up."""

import numpy as np
import pytest
from robosuite.models.objects import BallObject
from robosuite.utils.mjcf_utils import array_to_string

from robosuite_tasks import ContactRichEnv
from robosuite_tasks.cameras import CAMERA_MJCF_NAMES
from tests.conftest import make_env

MARKER_POS = np.array([0.15, 0.12, 0.86])  # off-centre, so a flipped image misplaces it


class MarkerEnv(ContactRichEnv):
    """The base scene with a red sphere floating at a known point."""

    def _task_objects(self):
        self.marker = BallObject(name="marker", size=[0.02], rgba=[1, 0, 0, 1], obj_type="visual", joints=None)
        self.marker.get_obj().set("pos", array_to_string(MARKER_POS))
        return [self.marker]


def project(env, camera, point, height, width):
    """Pixel (row, col) of a world point through a MuJoCo camera (looks along -z, +y up)."""
    cam_id = env.sim.model.camera_name2id(CAMERA_MJCF_NAMES[camera])
    pos = env.sim.data.cam_xpos[cam_id]
    rot = env.sim.data.cam_xmat[cam_id].reshape(3, 3)
    p = rot.T @ (point - pos)
    f = 0.5 * height / np.tan(np.deg2rad(env.sim.model.cam_fovy[cam_id]) / 2)
    return height / 2 - f * p[1] / -p[2], width / 2 + f * p[0] / -p[2]


def red_centroid(img):
    mask = (img[..., 0] > 150) & (img[..., 1] < 60) & (img[..., 2] < 60)
    assert mask.sum() > 3, "marker not visible"
    rows, cols = np.nonzero(mask)
    return rows.mean(), cols.mean()


@pytest.fixture(scope="module")
def marker_env():
    e = MarkerEnv(robots="Rizon4s", camera_size=(96, 128))
    yield e
    e.close()


def test_every_camera_gives_an_image_of_the_configured_size(marker_env):
    obs = marker_env.reset(seed=0)
    for cam in ("wrist", "left", "right"):
        img = obs[f"{cam}_image"]
        assert img.shape == (96, 128, 3) and img.dtype == np.uint8
        assert img.std() > 5  # not a blank frame


def test_default_images_are_84_by_84():
    env = make_env(camera_names=("wrist",))
    assert env.reset(seed=0)["wrist_image"].shape == (84, 84, 3)


@pytest.mark.parametrize("camera", ["left", "right"])
def test_external_images_are_right_way_up(marker_env, camera):
    """A marker appears where the pinhole model puts it, with row 0 at the top of the image."""
    obs = marker_env.reset(seed=0)
    row, col = red_centroid(obs[f"{camera}_image"])
    exp_row, exp_col = project(marker_env, camera, MARKER_POS, 96, 128)
    assert abs(row - exp_row) < 3 and abs(col - exp_col) < 3


def test_the_wrist_camera_sees_the_fingers_at_the_bottom_of_its_image(marker_env):
    obs = marker_env.reset(seed=0)
    img = obs["wrist_image"].astype(float)
    gripper = marker_env.sim.data.site_xpos[marker_env.tcp_site_id]
    row, _ = project(marker_env, "wrist", gripper, 96, 128)
    assert row > 0.6 * 96  # the TCP projects into the lower part of the frame ...
    assert img[-10:].mean() < img[:30].mean()  # ... where the dark fingers are, below a bright table


def test_the_external_cameras_see_different_views(marker_env):
    obs = marker_env.reset(seed=0)
    assert np.abs(obs["left_image"].astype(int) - obs["right_image"].astype(int)).mean() > 5


def test_an_unknown_camera_name_is_rejected_with_the_allowed_names():
    with pytest.raises(ValueError, match=r"top.*\['left', 'right', 'wrist'\]"):
        make_env(camera_names=("wrist", "top"))


def test_no_cameras_means_no_offscreen_renderer():
    env = make_env(camera_names=())
    assert not env.has_offscreen_renderer
    assert not any(k.endswith("_image") for k in env.reset(seed=0))
