"""robosuite's keyword arguments: each is accepted with its robosuite meaning, or refused with a clear error.

A robosuite user makes every environment with `robosuite.make(name, robots=..., has_renderer=...,
has_offscreen_renderer=..., use_camera_obs=...)`; the benchmark's tasks take the same call.
"""

import logging

import numpy as np
import pytest
import robosuite

from tests.conftest import hold_action, run

TASK_ENVS = ["ChargerPlugIn", "USBPlugIn", "DrawerOpening", "Wiping", "WipingOOD"]
ROBOSUITE_HEADLESS = dict(robots="Rizon4s", has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False)


def make(**kwargs):
    kwargs.setdefault("robots", "Rizon4s")
    return robosuite.make("ContactRichEnv", **kwargs)


def images(obs):
    return {k: v.shape for k, v in obs.items() if k.endswith("_image")}


# ------------------------------------------------------------------ the standard headless call
@pytest.mark.parametrize("name", ["ContactRichEnv", *TASK_ENVS])
def test_every_env_takes_robosuites_headless_call(name):
    env = robosuite.make(name, **ROBOSUITE_HEADLESS)
    obs = env.reset(seed=0)
    assert not images(obs) and not env.has_offscreen_renderer and not env.use_camera_obs
    obs, reward, done, info = env.step(hold_action(env, env.gripper_width()))
    assert obs["wrench_hist"].shape == (36, 6) and reward == 0.0 and not done
    env.close()


# ------------------------------------------------------------------ cameras
def test_use_camera_obs_gives_all_three_cameras_by_default_in_either_obs_mode():
    env = make(obs_mode="state", use_camera_obs=True, camera_heights=16, camera_widths=24)
    obs = env.reset(seed=0)
    assert images(obs) == {f"{c}_image": (16, 24, 3) for c in ("wrist", "left", "right")}
    assert "object_state" in obs and env.use_camera_obs
    env.close()


def test_camera_names_may_be_a_str_and_sizes_one_per_camera_as_in_robosuite():
    env = make(use_camera_obs=True, camera_names=["left", "right"], camera_heights=[16, 24], camera_widths=32)
    assert images(env.reset(seed=0)) == {"left_image": (16, 32, 3), "right_image": (24, 32, 3)}
    assert env.camera_size is None  # no size shared by every camera
    env.close()
    env = make(camera_names="wrist", camera_size=(16, 24), camera_heights=16)  # agreeing values are fine
    assert images(env.reset(seed=0)) == {"wrist_image": (16, 24, 3)} and env.camera_size == (16, 24)
    env.close()


@pytest.mark.parametrize("kwargs, match", [
    (dict(use_camera_obs=False, camera_names=("wrist",)), r"use_camera_obs=False contradicts camera_names"),
    (dict(use_camera_obs=True, camera_names=()), r"use_camera_obs=True needs at least one camera"),
    (dict(use_camera_obs="yes"), r"use_camera_obs='yes'"),
    (dict(camera_names="agentview"), r"unknown camera name\(s\) \['agentview'\]"),
    (dict(camera_size=32, camera_heights=16), r"camera_heights=16 conflicts with camera_size=32"),
    (dict(camera_size=(32, 48), camera_widths=[48, 48, 40]), r"camera_widths=.* conflicts with camera_size"),
    (dict(camera_heights=[16, 16]), r"camera_heights=\[16, 16\]: expected an int or one value per camera"),
    (dict(camera_widths=4), r"camera_widths=4: expected an integer >= 8"),
])
def test_contradicting_camera_arguments_are_refused_before_the_scene_is_built(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make(**kwargs)


def test_without_an_offscreen_renderer_cameras_are_a_clear_error_not_robosuites_invalid_sensor(caplog):
    with caplog.at_level(logging.DEBUG):
        expected = r"has_offscreen_renderer=False, but the cameras \['wrist', 'left', 'right'\]"
        with pytest.raises(ValueError, match=expected):
            make(has_offscreen_renderer=False)  # image mode: the three cameras by default
        env = make(obs_mode="state", has_offscreen_renderer=False)  # state mode: no cameras, nothing to render
        obs = env.reset(seed=0)
    assert not images(obs) and "object_state" in obs
    sensor_logs = [r for r in caplog.records if r.levelno >= logging.ERROR or "sensor" in r.getMessage()]
    assert not sensor_logs, caplog.text  # robosuite checked no camera sensor it could not run
    env.close()


# ------------------------------------------------------------------ timing, episode end, reward
def test_control_freq_is_only_the_benchmarks_24_hz():
    assert make(control_freq=24, camera_names=()).control_freq == 24
    with pytest.raises(ValueError, match=r"control_freq=20: the benchmark runs at f_c = 24 Hz"):
        make(control_freq=20)
    with pytest.raises(ValueError, match=r"control_freq='fast'"):
        make(control_freq="fast")


def test_ignore_done_runs_past_the_horizon():
    env = make(camera_names=(), horizon=3, ignore_done=True)
    env.reset(seed=0)
    a = hold_action(env)
    assert not any(env.step(a)[2] for _ in range(6))
    env.close()


def test_reward_shaping_is_refused_the_reward_is_the_sparse_success_indicator():
    env = make(camera_names=(), reward_shaping=False)
    env.reset(seed=0)
    assert env.step(hold_action(env))[1] == 0.0
    env.close()
    with pytest.raises(ValueError, match=r"reward_shaping=True: .*sparse success indicator"):
        make(reward_shaping=True)


@pytest.mark.parametrize("name, value", [("hard_reset", True), ("initialization_noise", "default"),
                                         ("lite_physics", False), ("camera_depths", True),
                                         ("camera_segmentations", "instance"), ("gripper_types", "PandaGripper")])
def test_arguments_the_scene_fixes_accept_only_their_fixed_value(name, value):
    with pytest.raises(ValueError, match=rf"{name}={value!r}: ContactRichEnv accepts only"):
        make(**{name: value})


def test_the_fixed_values_themselves_are_accepted():
    env = make(camera_names=(), hard_reset=False, initialization_noise=None, lite_physics=True, camera_depths=False,
               camera_segmentations=None, gripper_types="default")
    env.close()


# ------------------------------------------------------------------ on-screen viewer
def test_has_renderer_on_a_headless_machine_names_display_and_mujoco_gl(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match=r"has_renderer=True .* needs a display.*DISPLAY.*MUJOCO_GL"):
        make(camera_names=(), has_renderer=True)


class FakePassiveViewer:
    """Stands in for mujoco.viewer.launch_passive's handle (no display here)."""

    def __init__(self):
        self.syncs, self.closed = 0, False
        self.opt = type("Opt", (), {"geomgroup": np.ones(6)})()
        self.cam = type("Cam", (), {})()

    def sync(self):
        self.syncs += 1

    def close(self):
        self.closed = True


def test_has_renderer_syncs_robosuites_mjviewer_every_step_showing_render_camera(monkeypatch):
    from robosuite.renderers.viewer import mjviewer_renderer

    launched = []
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(mjviewer_renderer.viewer, "launch_passive",
                        lambda *a, **k: launched.append(FakePassiveViewer()) or launched[-1])
    env = make(camera_names=(), has_renderer=True, render_camera="left")
    env.reset(seed=0)
    run(env, hold_action(env), 3)
    assert len(launched) == 1 and launched[0].syncs == 3
    assert launched[0].cam.fixedcamid == env.sim.model.camera_name2id("left")
    env.reset(seed=0)  # robosuite closes mjviewer at reset and relaunches it at the next step
    env.step(hold_action(env))
    assert launched[0].closed and len(launched) == 2
    env.close()


def test_render_camera_takes_public_and_mjcf_names_and_refuses_unknown_ones():
    assert make(camera_names=(), render_camera="wrist").render_camera == ["robot0_eye_in_hand"]
    assert make(camera_names=(), render_camera="frontview").render_camera == ["frontview"]
    with pytest.raises(ValueError, match=r"render_camera: unknown camera\(s\) \['top'\].*frontview"):
        make(camera_names=(), render_camera="top")
    with pytest.raises(ValueError, match=r"renderer='mjviewer' shows one camera"):
        make(camera_names=(), render_camera=["left", "right"])


def test_renderer_takes_robosuites_names():
    assert make(camera_names=(), renderer="mujoco").renderer == "mujoco"
    with pytest.raises(ValueError, match=r"renderer='opengl': expected one of \('mjviewer', 'mujoco'\)"):
        make(renderer="opengl")


# ------------------------------------------------------------------ seeds
@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_a_seed_that_is_not_a_non_negative_integer_is_refused_naming_seed(env, seed):
    with pytest.raises(ValueError, match=r"seed=.*expected an integer"):
        env.reset(seed=seed)
    with pytest.raises(ValueError, match=r"seed=.*expected an integer"):
        make(camera_names=(), seed=seed)


def test_a_numpy_integer_seed_is_the_same_seed(env):
    a = env.reset(seed=np.int64(3))["tcp_pose"], env.rng.random()
    b = env.reset(seed=3)["tcp_pose"], env.rng.random()
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1] and env.seed == 3 and type(env.seed) is int
