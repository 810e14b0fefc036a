"""DrawerOpening: pick, unlock (break the detent), pull (without binding), done -- paper Sec. IV-B."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from phaforce_bench.core.registry import get_task
from phaforce_bench.core.rollout import SIGNAL_KEYS, label_agreement, rollout_expert
from robosuite_tasks.drawer import constants
from robosuite_tasks.drawer.constants import DETENT_TRAVEL, JAM_FRICTION
from robosuite_tasks.drawer.env import DrawerOpening
from robosuite_tasks.drawer.expert import DrawerExpert
from robosuite_tasks.drawer.labels import label_drawer
from robosuite_tasks.drawer.spec import DRAWER
from tests.conftest import hold_action, make_env, run

EXPERT_SEEDS = (500, 501, 502, 503)
STIFF_SPEC = dataclasses.replace(DRAWER, expert=lambda env, rng: DrawerExpert(env, rng, compliant=False))


@pytest.fixture(scope="module")
def env():
    e = make_env("DrawerOpening", obs_mode="state")
    yield e
    e.close()


@pytest.fixture(scope="module")
def expert_episodes(env):
    return {s: rollout_expert(env, DRAWER, s, record_images=False) for s in EXPERT_SEEDS}


def push(env, force_world, steps):
    """Hold the arm still while a constant world-frame force acts on the drawer body."""
    d = env.sim.data
    d.xfrc_applied[env.drawer_body_id, :3] = force_world
    try:
        return run(env, hold_action(env, 0.05), steps)
    finally:
        d.xfrc_applied[env.drawer_body_id, :3] = 0.0


def lateral_dir(env):
    u = env.drawer_axis()
    return np.array([-u[1], u[0], 0.0])


# ------------------------------------------------------------ declaration
def test_phase_table_and_masks_equal_the_papers_table():
    assert DRAWER.phase_names == ("pick", "unlock", "pull", "done")
    np.testing.assert_array_equal(DRAWER.subspace_masks(), [
        [0, 0, 0, 0, 0, 0],  # pick: no Fast correction
        [1, 1, 0, 0, 0, 0],  # unlock: x, y
        [1, 1, 0, 1, 1, 0],  # pull: x, y, roll, pitch
        [0, 0, 0, 0, 0, 0],  # done
    ])
    assert get_task("drawer") is DRAWER
    assert DRAWER.env_name == "DrawerOpening" and DRAWER.gym_id == "DrawerOpening-v0"


def test_pull_teacher_is_zero_along_the_pull_z_and_the_twist_yaw():
    wrench = np.array([3.0, -2.0, 12.0, 0.4, -0.3, 0.2])
    targets = DRAWER.teacher_targets(wrench)
    pull, unlock = targets[2], targets[1]
    assert pull[2] == 0.0 and pull[5] == 0.0
    assert np.all(unlock[2:] == 0.0)
    # On the active channels the teacher yields along the external wrench: it relieves the load.
    assert np.all(np.sign(pull[[0, 1, 3, 4]]) == np.sign(wrench[[0, 1, 3, 4]]))
    assert np.all(targets[[0, 3]] == 0.0)


def test_the_experts_compliance_is_the_declared_teacher_of_its_phase():
    expert = DrawerExpert(None, np.random.default_rng(0))
    for wrench in np.random.default_rng(1).normal(0.0, 5.0, (8, 6)):
        for phase in ("unlock", "pull"):
            np.testing.assert_array_equal(expert.teachers[phase](wrench),
                                          DRAWER.phases[DRAWER.phase_index(phase)].teacher(wrench))


def test_the_gym_id_builds_the_state_observation_without_hidden_quantities():
    genv = gym.make("phaforce_bench/DrawerOpening-v0", obs_mode="state", camera_names=())
    try:
        obs, _ = genv.reset(seed=3)
        assert obs["object_state"].shape == (5,)  # handle position (3) + cabinet yaw (cos, sin)
        assert list(genv.unwrapped.env.perceived_state()) == ["handle_pos", "cabinet_yaw"]
    finally:
        genv.close()


# ---------------------------------------------------------------- physics
def test_the_drawer_holds_below_the_breakaway_force_and_opens_above_it(env):
    env.reset(seed=0)
    u, f_break = env.drawer_axis(), env.breakaway_force
    push(env, (f_break - 2.0) * u, 24)
    assert env.drawer_opening() < 0.0005
    assert not env.evaluate()["unlocked"]
    d = env.sim.data
    d.xfrc_applied[env.drawer_body_id, :3] = (f_break + 2.0) * u
    try:
        for _ in range(24):
            env.step(hold_action(env, 0.05))
            if env.drawer_opening() > DETENT_TRAVEL:
                break
    finally:
        d.xfrc_applied[env.drawer_body_id, :3] = 0.0
    ev = env.evaluate()
    assert ev["unlocked"] and ev["drawer_opening"] > DETENT_TRAVEL
    assert ev["drawer_friction"] == pytest.approx(env.kinetic_friction, abs=0.2)  # past the detent: kinetic


def test_a_lateral_load_raises_the_friction_and_a_large_one_jams_the_drawer(env):
    env.reset(seed=0)
    u, side = env.drawer_axis(), lateral_dir(env)
    push(env, 3.0 * side, 12)  # below the jam force: binding friction only
    ev = env.evaluate()
    assert not ev["jammed"] and ev["lateral_force"] == pytest.approx(3.0, abs=0.1)
    assert ev["drawer_friction"] == pytest.approx(env.breakaway_force + constants.BINDING_COEFF * 3.0, abs=0.1)
    # Off-axis pull: 10 N sideways with an axial pull well above the breakaway force.
    push(env, 10.0 * side + (env.breakaway_force + 8.0) * u, 24)
    ev = env.evaluate()
    assert ev["jammed"] and ev["drawer_friction"] == JAM_FRICTION
    assert ev["drawer_opening"] < DETENT_TRAVEL / 4  # it crept while the lateral load built up, then stuck
    # The same axial pull without the lateral load frees and opens it.
    push(env, (env.breakaway_force + 2.0) * u, 6)
    ev = env.evaluate()
    assert not ev["jammed"] and ev["drawer_opening"] > DETENT_TRAVEL


def test_success_is_false_below_the_documented_opening(env):
    env.reset(seed=0)
    d = env.sim.data
    for opening, expected in ((0.0, False), (constants.SUCCESS_OPENING - 0.002, False),
                              (constants.SUCCESS_OPENING + 0.002, True)):
        d.qpos[env.drawer_qpos_adr] = opening
        env.sim.forward()
        ev = env.evaluate()
        assert ev["success"] is expected and ev["drawer_opening"] == pytest.approx(opening)
    assert not ev["handle_grasped"]  # the gripper is nowhere near the handle


# ------------------------------------------------------------- perception
def test_perceived_state_is_the_true_pose_with_one_fixed_error_per_episode(env):
    env.reset(seed=9)
    geometry = env.task_geometry()
    seen0 = env.perceived_state()
    err = seen0["handle_pos"] - np.asarray(geometry["handle_pos"])
    assert 0.0 < np.linalg.norm(err) < 0.03
    yaw = np.arctan2(seen0["cabinet_yaw"][1], seen0["cabinet_yaw"][0])
    assert 0.0 < abs(yaw - geometry["cabinet_yaw"]) < np.deg2rad(10)
    np.testing.assert_allclose(np.linalg.norm(geometry["drawer_axis"]), 1.0)
    run(env, hold_action(env, 0.05), 3)
    np.testing.assert_allclose(env.perceived_state()["handle_pos"], seen0["handle_pos"])  # error fixed
    env.reset(seed=9)
    np.testing.assert_allclose(env.perceived_state()["handle_pos"], seen0["handle_pos"])  # reproducible


# ----------------------------------------------------------------- expert
def test_the_compliant_expert_opens_the_drawer_without_jamming(expert_episodes):
    for seed, ep in expert_episodes.items():
        metrics = DRAWER.episode_metrics(ep.evaluations, ep.expert_phase)
        assert ep.success, seed
        assert ep.termination_reason == "expert_done", seed
        assert metrics["jammed"] == 0.0 and metrics["final_opening"] >= constants.SUCCESS_OPENING, seed
        assert set(np.unique(ep.expert_phase)) == {0, 1, 2, 3} and np.all(np.diff(ep.expert_phase) >= 0), seed


def test_no_simulation_instability_in_expert_episodes(expert_episodes):
    for ep in expert_episodes.values():
        assert not any(e["unstable"] for e in ep.evaluations)
        assert np.all(np.isfinite(ep.signals["wrench"]))


def test_a_stiff_straight_pull_jams_or_fails_where_the_compliant_one_succeeds(env, expert_episodes):
    stiff = [rollout_expert(env, STIFF_SPEC, s, record_images=False) for s in EXPERT_SEEDS]
    stiff_failed = sum(not ep.success for ep in stiff)
    stiff_jammed = sum(STIFF_SPEC.episode_metrics(ep.evaluations, ep.expert_phase)["jammed"] for ep in stiff)
    compliant_failed = sum(not ep.success for ep in expert_episodes.values())
    assert compliant_failed == 0
    assert stiff_failed >= 2 and stiff_jammed >= 2


# --------------------------------------------------------------- labeller
def test_the_labeller_recovers_the_experts_phases_from_recorded_signals(expert_episodes):
    ep = expert_episodes[EXPERT_SEEDS[0]]
    signals = {k: ep.signals[k] for k in SIGNAL_KEYS}  # what teleoperated data would have
    contact, phase = label_drawer(signals, ep.geometry)
    assert contact.shape == phase.shape == (ep.length,)
    assert np.all(np.diff(phase) >= 0) and phase[0] == 0 and phase[-1] == 3
    assert label_agreement(DRAWER, ep) >= 0.9
    holding = (phase == 1) | (phase == 2)
    assert contact[holding].mean() > 0.9  # holding the handle against the detent / friction
    assert contact[:20].sum() == 0  # free space at the start


def test_the_labeller_keeps_pick_until_the_gripper_closes_on_the_handle(expert_episodes):
    ep = expert_episodes[EXPERT_SEEDS[1]]
    t_close = int(np.argmax(ep.expert_phase == 1))
    signals = {k: v[: t_close - 5] for k, v in ep.signals.items()}
    contact, phase = label_drawer(signals, ep.geometry)
    assert np.all(phase == 0)
    # Closing on nothing (width -> 0) is not a grasp either.
    signals = {k: v.copy() for k, v in ep.signals.items()}
    signals["gripper_width"][:] = 0.0
    assert np.all(label_drawer(signals, ep.geometry)[1] == 0)


def test_episode_metrics_name_the_declared_quantities(expert_episodes):
    ep = expert_episodes[EXPERT_SEEDS[0]]
    metrics = DRAWER.episode_metrics(ep.evaluations, ep.expert_phase)
    assert tuple(metrics) == DRAWER.metrics
    assert 0.0 < metrics["pull_lateral_force"] <= metrics["max_pull_lateral_force"] < constants.JAM_FORCE


# ----------------------------------------------------------------- inputs
@pytest.mark.parametrize("kwargs, match", [
    (dict(success_opening=0.5), "success_opening"),
    (dict(success_opening=0.001), "success_opening"),
    (dict(breakaway_force_range=(14.0, 10.0)), "breakaway_force_range"),
    (dict(breakaway_force_range="strong"), "breakaway_force_range"),
    (dict(kinetic_friction_range=(-1.0, 2.0)), "kinetic_friction_range"),
    (dict(binding_coeff=-0.5), "binding_coeff"),
    (dict(jam_force=0.0), "jam_force"),
    (dict(cabinet_yaw_range=1.0), "cabinet_yaw_range"),
])
def test_bad_env_kwargs_are_rejected_with_the_name_of_the_kwarg(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DrawerOpening(obs_mode="state", camera_names=(), **kwargs)
