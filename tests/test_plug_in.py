"""Charger and USB plug-in (paper Sec. IV-B (i), (ii)): phases, success, teachers, expert, labeller."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from phaforce_bench.core.fast import ResidualIntegrator
from phaforce_bench.lib.geometry import axis_angle_to_quat, quat_multiply, quat_to_mat, tcp_down_quat, yaw_to_quat
from phaforce_bench.core.registry import get_task
from phaforce_bench.core.rollout import label_agreement, rollout_expert
from phaforce_bench.lib.spec import ALPHA
from robosuite_tasks.plug_in import constants
from robosuite_tasks.plug_in.env import ChargerPlugIn, USBPlugIn
from robosuite_tasks.plug_in.expert import BlindInsertionExpert, PlugInExpert
from robosuite_tasks.plug_in.spec import CHARGER, USB
from tests.conftest import hold_action, make_env, run

SPECS = {"charger": CHARGER, "usb": USB}


@pytest.fixture(scope="module")
def envs():
    made = {name: make_env(spec.env_name, obs_mode="state") for name, spec in SPECS.items()}
    yield made
    for e in made.values():
        e.close()


_EPISODES = {}


def episode(envs, task, seed, expert=None):
    """One expert episode per (task, seed, expert), recorded once per test session."""
    key = (task, seed, expert.__name__ if expert else "expert")
    if key not in _EPISODES:
        spec = SPECS[task] if expert is None else dataclasses.replace(SPECS[task], expert=expert)
        _EPISODES[key] = rollout_expert(envs[task], spec, seed, record_images=False)
    return _EPISODES[key]


def drive_tip_to(env, offset, steps=48, settle=0, quat=None):
    """Drive the arm's target so the pin tip ends at `offset` (socket frame, from the entrance centre,
    z up) over `steps` control steps, then hold that target for `settle` more."""
    g = env.task_geometry()
    s_rot = quat_to_mat(yaw_to_quat(g["socket_yaw"]))
    quat = tcp_down_quat(g["socket_yaw"]) if quat is None else quat
    tip = np.asarray(g["socket_entrance"]) + s_rot @ np.asarray(offset)
    goal = tip - quat_to_mat(quat) @ np.asarray(g["pin_tip_tcp"])
    start = env.tcp_pose()[0]
    obs, evaluations = None, []
    for k in range(1, steps + settle + 1):
        pos = start + (goal - start) * min(k / steps, 1.0)
        obs, _, _, info = env.step(np.concatenate((pos, quat, [0.0])))
        evaluations.append(info["evaluate"])
    return obs, evaluations


def place_plug(env, depth, tilt_deg=0.0):
    """Put the plug (kinematically) with its pin tip `depth` below the entrance, tilted about the socket's y axis."""
    g = env.task_geometry()
    tilt = axis_angle_to_quat(np.array((0.0, np.deg2rad(tilt_deg), 0.0)))
    quat = quat_multiply(tcp_down_quat(g["socket_yaw"]), tilt)
    rot = quat_to_mat(quat)
    tip_body = np.array((0.0, 0.0, constants.PLUG_BODY_BOTTOM_Z + env.pin_length))
    pos = np.asarray(g["socket_entrance"]) - np.array((0.0, 0.0, depth)) - rot @ tip_body
    d = env.sim.data
    d.qpos[env.plug_qpos_adr:env.plug_qpos_adr + 7] = np.concatenate((pos, quat[[3, 0, 1, 2]]))
    env.sim.forward()
    return env.evaluate()


# ------------------------------------------------------------------ declaration
def test_phases_and_corrective_subspaces_are_the_papers_table():
    for spec in SPECS.values():
        assert spec.phase_names == ("approach", "search", "recovery", "insert", "done")
        np.testing.assert_array_equal(spec.subspace_masks(), [
            [0, 0, 0, 0, 0, 0],  # approach
            [1, 1, 0, 0, 0, 1],  # search: x, y, yaw
            [0, 0, 0, 0, 0, 0],  # recovery: handled by Slow, no Fast subspace
            [0, 0, 1, 0, 0, 1],  # insert: z, yaw
            [0, 0, 0, 0, 0, 0],  # done
        ])
    assert get_task("charger") is CHARGER and get_task("usb") is USB
    assert (CHARGER.env_name, USB.env_name) == ("ChargerPlugIn", "USBPlugIn")
    for gym_id in ("ChargerPlugIn-v0", "USBPlugIn-v0"):
        assert f"phaforce_bench/{gym_id}" in gym.registry


def test_the_usb_fit_is_tighter_than_the_chargers(envs):
    assert ChargerPlugIn._clearance > USBPlugIn._clearance
    for env in envs.values():
        g = env.task_geometry()
        np.testing.assert_allclose(np.subtract(g["hole_half_xy"], g["pin_half_xy"]), env.clearance)
    assert envs["usb"].pin_half_xy[1] < envs["charger"].pin_half_xy[1]


def test_search_teacher_follows_the_lateral_push_and_yaw_torque_and_forbids_z_roll_pitch():
    wrench = np.array([2.0, -1.0, -5.0, 0.1, 0.2, 0.03])
    search = CHARGER.phases[CHARGER.phase_index("search")].teacher
    np.testing.assert_allclose(search(wrench), ALPHA * np.array([2.0, -1.0, 0.0, 0.0, 0.0, 0.03]))
    insert = CHARGER.phases[CHARGER.phase_index("insert")].teacher
    light, hard = insert(np.array([0, 0, -2.0, 0.1, 0.1, 0.05])), insert(np.array([0, 0, -14.0, 0, 0, 0]))
    assert light[2] > 0 > hard[2]  # too light: push deeper (+z_TCP); too hard: back off
    assert light[5] > 0 and light[0] == light[1] == light[3] == light[4] == 0.0
    assert insert(np.array([0, 0, constants.INSERT_FZ_TARGET, 0, 0, 0]))[2] == 0.0


# --------------------------------------------------------------------- physics
def test_the_plug_starts_grasped_with_its_weight_compensated(envs):
    env = envs["charger"]
    env.reset(seed=3)
    rel0 = env.plug_pose()[0] - env.tcp_pose()[0]
    obs = run(env, hold_action(env), 24)
    assert np.linalg.norm(obs["wrench"][:3]) < 0.5  # payload declared: free space reads ~0
    assert np.linalg.norm(env.plug_pose()[0] - env.tcp_pose()[0] - rel0) < 2e-4  # it does not slide
    assert obs["gripper_width"][0] == pytest.approx(2 * constants.PLUG_BODY_HALF[1], abs=1e-3)


def test_a_plug_held_half_way_in_the_socket_is_not_a_success(envs):
    env = envs["charger"]
    env.reset(seed=4)
    drive_tip_to(env, (0.0, 0.0, 0.005))
    _, evaluations = drive_tip_to(env, (0.0, 0.0, -env.pin_length / 2), steps=36, settle=12)
    e = evaluations[-1]
    assert e["insertion_depth"] == pytest.approx(env.pin_length / 2, abs=1.5e-3)
    assert not e["success"] and e["depth_error"] > 0.005
    assert not e["pin_in_wall"] and not e["unstable"]


def test_a_fully_seated_plug_tilted_6_deg_is_not_a_success(envs):
    env = envs["usb"]
    env.reset(seed=5)
    seated = place_plug(env, env.pin_length)
    assert seated["success"] and seated["axis_angle_error"] < 0.1
    tilted = place_plug(env, env.pin_length, tilt_deg=6.0)
    assert abs(tilted["depth_error"]) < 1e-6 and tilted["axis_angle_error"] == pytest.approx(6.0, abs=0.05)
    assert not tilted["success"]
    assert not place_plug(env, env.pin_length - 0.0015)["success"]  # 1.5 mm short: partial insertion


def test_the_search_teacher_relieves_a_lateral_load_against_the_hole_wall(envs):
    """Fed back through the residual integrator, the search teacher moves the plug along the push."""
    env = envs["charger"]
    env.reset(seed=6)
    drive_tip_to(env, (0.0, 0.0, 0.004))
    drive_tip_to(env, (0.0, 0.0, -0.004), steps=24, settle=6)
    s_x = quat_to_mat(yaw_to_quat(env.task_geometry()["socket_yaw"]))[:, 0]
    pos, quat = env.tcp_pose()
    slow = np.concatenate((pos + 0.003 * s_x, quat, [0.0]))  # the slow plan presses 3 mm into the +x wall
    obs = run(env, slow, 24)
    f0 = obs["wrench"].copy()  # the wall's push back, TCP frame
    assert np.linalg.norm(f0[:2]) > 1.5
    teacher = CHARGER.phases[CHARGER.phase_index("search")].teacher
    fast = ResidualIntegrator()
    first_move = None
    for _ in range(72):
        delta = teacher(obs["wrench"])
        assert delta[2] == delta[3] == delta[4] == 0.0  # forbidden channels: z, roll, pitch
        fast.update(delta, contact_prob=1.0)  # pressed on the wall throughout
        action = fast.compose(slow)
        if first_move is None:
            first_move = action[:3] - slow[:3]
        obs, *_ = env.step(action)
    rot = quat_to_mat(quat)
    assert np.dot(first_move, rot @ f0[:3]) > 0  # moved along the measured lateral push
    assert np.linalg.norm(obs["wrench"][:2]) < 0.35 * np.linalg.norm(f0[:2])
    assert not env.evaluate()["pin_in_wall"]


def test_pressing_hard_on_the_rim_rotates_the_plug_in_the_grasp(envs):
    """The paper's in-hand rotation failure: a ~17 N push on the rim makes the grasp slip."""
    env = envs["charger"]
    env.reset(seed=8)
    tilt0 = env.evaluate()["axis_angle_error"]
    drive_tip_to(env, (0.0035, 0.0, 0.004))  # 3.5 mm off the axis: the pin's end lands on the rim
    obs, evaluations = drive_tip_to(env, (0.0035, 0.0, -0.025), steps=60, settle=48)  # target 25 mm down
    assert obs["wrench"][2] < -12.0  # pressing hard
    assert max(e["axis_angle_error"] for e in evaluations) > tilt0 + 1.5
    assert not any(e["unstable"] or e["pin_in_wall"] for e in evaluations)


# ---------------------------------------------------------------------- expert
@pytest.mark.parametrize("task", ["charger", "usb"])
def test_the_force_aware_expert_seats_the_plug(envs, task):
    for seed in (500, 501):
        ep = episode(envs, task, seed)
        assert ep.success, (task, seed, ep.evaluations[-1])
        assert ep.termination_reason == "expert_done"
        names = [SPECS[task].phase_names[k] for k in ep.expert_phase]
        assert names[0] == "approach" and names[-1] == "done" and "insert" in names
        assert not any(e["unstable"] or e["pin_in_wall"] for e in ep.evaluations)
        assert max(e["penetration"] for e in ep.evaluations) < 3e-4  # never deeper than 0.3 mm into a wall
        assert max(e["axis_angle_error"] for e in ep.evaluations) < 3.0  # no slip under the expert's forces


def test_a_missed_search_retreats_re_centres_and_retries(envs):
    class ShortSpiral(PlugInExpert):
        spiral_max_radius = 0.002

    ep = episode(envs, "usb", 501, expert=ShortSpiral)
    names = [USB.phase_names[k] for k in ep.expert_phase]
    assert "recovery" in names and ep.success
    first = names.index("recovery")
    assert "search" in names[first:]  # touched down again and searched on
    assert label_agreement(USB, ep) >= 0.85
    _, phase = USB.labeller(ep.signals, ep.geometry)
    assert USB.phase_index("recovery") in phase


def test_blind_insertion_without_force_feedback_mostly_fails(envs):
    results = [episode(envs, "usb", seed, expert=BlindInsertionExpert).success for seed in range(500, 506)]
    assert results.count(False) >= 1
    assert np.mean(results) <= 0.5


# -------------------------------------------------------------------- labeller
@pytest.mark.parametrize("task", ["charger", "usb"])
def test_the_labeller_agrees_with_the_expert_from_recorded_signals_only(envs, task):
    spec = SPECS[task]
    ep = episode(envs, task, 500)
    signals = {k: ep.signals[k] for k in ("wrench", "tcp_pose", "gripper_width")}
    contact, phase = spec.labeller(signals, ep.geometry)
    assert contact.shape == phase.shape == (ep.length,)
    assert label_agreement(spec, ep) >= 0.85
    approach, search = spec.phase_index("approach"), spec.phase_index("search")
    assert phase[0] == approach and phase[-1] == spec.phase_index("done")
    assert not contact[phase == approach].any()
    assert contact[phase == search].mean() > 0.9
    order = phase[np.r_[True, phase[1:] != phase[:-1]]]  # the phase sequence, without repeats
    assert list(order[:1]) == [approach] and spec.phase_index("insert") in order


def test_episode_metrics_summarise_the_insertion(envs):
    ep = episode(envs, "charger", 500)
    _, phase = CHARGER.labeller(ep.signals, ep.geometry)
    m = CHARGER.episode_metrics(ep.evaluations, phase)
    assert set(m) == set(CHARGER.metrics)
    assert m["success"] == 1.0 and m["depth_error_mm"] < 1.0 and m["recoveries"] == 0.0
    assert m["success_once"] == 1.0
    pushed_out = ep.evaluations[:-1] + [{**ep.evaluations[-1], "success": False}]  # seated once, not at the end
    m = CHARGER.episode_metrics(pushed_out, phase)
    assert m["success"] == 0.0 and m["success_once"] == 1.0


# ------------------------------------------------------------------ env contract
def test_the_state_observation_is_the_perceived_socket_pose_only(envs):
    env = envs["usb"]
    obs = env.reset(seed=8)
    per = env.perceived_state()
    assert list(per) == ["socket_pos", "socket_yaw"]  # no depth, clearance or plug pose
    assert obs["object_state"].shape == (5,)
    np.testing.assert_allclose(np.linalg.norm(per["socket_yaw"]), 1.0)
    g = env.task_geometry()
    err = per["socket_pos"] - np.asarray(g["socket_entrance"])
    assert 0 < np.linalg.norm(err) < 0.03
    obs2, *_ = env.step(hold_action(env))
    np.testing.assert_array_equal(obs2["object_state"], obs["object_state"])  # drawn once per episode
    assert not np.array_equal(env.reset(seed=9)["object_state"], obs["object_state"])


def test_reset_with_a_seed_reproduces_the_episode(envs):
    env = envs["charger"]
    env.reset(seed=11)
    g1, s1 = env.task_geometry(), env.object_state()
    env.reset(seed=12)
    env.reset(seed=11)
    assert env.task_geometry() == g1
    np.testing.assert_array_equal(env.object_state(), s1)


@pytest.mark.parametrize("kwargs, match", [
    ({"clearance": -1e-4}, "clearance"),
    ({"clearance": 0.01}, "clearance"),
    ({"clearance": "tight"}, "clearance"),
    ({"chamfer": 0.005}, "chamfer"),
    ({"socket_xy_range": -0.01}, "socket_xy_range"),
    ({"socket_yaw_range": 2.0}, "socket_yaw_range"),
])
def test_bad_env_arguments_are_rejected_with_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        USBPlugIn(robots="Rizon4s", obs_mode="state", **kwargs)


def test_gymnasium_make_builds_the_usb_task():
    env = gym.make("phaforce_bench/USBPlugIn-v0", obs_mode="state", camera_names=())
    obs, _ = env.reset(seed=1)
    assert obs["object_state"].shape == (5,)
    action = np.concatenate((obs["tcp_pose"], [0.0]))
    obs, reward, terminated, truncated, info = env.step(action)
    assert not terminated and reward == 0.0 and "insertion_depth" in info["evaluate"]
    env.close()


def test_failed_plug_in_trials_are_classified_by_their_trajectory():
    from robosuite_tasks.plug_in.metrics import plug_in_failure_mode

    def step(depth=0.0, lateral=0.02, shift=0.0001, rotation=0.2, success=False):
        return {"success": success, "insertion_depth": depth, "full_depth": 0.012, "lateral_error": lateral,
                "in_hand_shift": shift, "in_hand_rotation": rotation}

    free = [step() for _ in range(5)]
    assert plug_in_failure_mode(free + [step(success=True, depth=0.012, lateral=0.0)], None) is None
    assert plug_in_failure_mode(free + [step(depth=-0.001, lateral=0.002)], None) == "stagnation"  # at the entrance
    assert plug_in_failure_mode(free + [step(depth=0.008, lateral=0.0002)], None) == "partial_insertion"
    assert plug_in_failure_mode(free[:2] + [step(shift=0.004)] + free[2:] + [step(depth=0.008)], None) == "slip"
    assert plug_in_failure_mode(free + [step(rotation=6.0)], None) == "slip"  # turned in the grip
    pressed_home = [step(depth=0.011, lateral=0.0002, shift=0.005)]  # pushed up in the grip once the pin is in
    assert plug_in_failure_mode(free + pressed_home, None) == "partial_insertion"
    assert plug_in_failure_mode(free, None) == "other"  # never got near the hole


def test_socket_offset_biases_the_perceived_socket_and_nothing_else():
    from phaforce_bench.core.registry import get_task

    spec = get_task("usb")
    seen = {}
    for offset in (0.0, 0.004):
        env = spec.make_env("state", socket_offset=offset)
        env.reset(seed=11)
        seen[offset] = (env.perceived_state()["socket_pos"].copy(), env.socket_entrance.copy())
        env.close()
    (p0, true0), (p1, true1) = seen[0.0], seen[0.004]
    np.testing.assert_allclose(p1 - p0, [0.004, 0.0, 0.0], atol=1e-12)  # the perception, biased
    np.testing.assert_array_equal(true0, true1)  # the world, the same episode
