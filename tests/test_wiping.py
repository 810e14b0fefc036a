"""Wiping and WipingOOD: the paper's wiping task, its OOD height shift, and why the Fast corrector matters there."""

import gymnasium as gym
import numpy as np
import pytest
import robosuite

from phaforce_bench.lib.geometry import quat_xyzw_to_wxyz, yaw_to_quat
from phaforce_bench.core.registry import get_task
from phaforce_bench.core.rollout import label_agreement, rollout_expert
from phaforce_bench.core.teacher_replay import contact_prob_from_wrench, replay_open_loop, replay_with_teacher
from robosuite_tasks.wiping.constants import MARKER_RGBA, OOD_BOARD_RAISE, SPONGE_HALF_SIZE
from robosuite_tasks.wiping.env import sliding_friction
from robosuite_tasks.wiping.expert import FORCE_TARGET_RANGE
from robosuite_tasks.wiping.labels import label_wiping
from robosuite_tasks.wiping.metrics import wiping_metrics, wiping_score
from robosuite_tasks.wiping.spec import WIPE_ID, WIPE_OOD
from tests.conftest import hold_action, run

SEED = 500
WIPING = WIPE_ID.phase_index("wiping")


def make(env_name="Wiping", **kwargs):
    kwargs.setdefault("obs_mode", "state")
    return robosuite.make(env_name, robots="Rizon4s", **kwargs)


@pytest.fixture(scope="module")
def id_env():
    e = make("Wiping")
    yield e
    e.close()


@pytest.fixture(scope="module")
def ood_env():
    e = make("WipingOOD")
    yield e
    e.close()


@pytest.fixture(scope="module")
def demo(id_env):
    """One ID expert demonstration (seed 500), shared by the expert, labeller and replay checks."""
    return rollout_expert(id_env, WIPE_ID, SEED)


@pytest.fixture(scope="module")
def schedule(demo):
    return label_wiping(demo.signals, demo.geometry)[1]


def own_metrics(episode):
    """The wiping table entries of an episode, over the phases labelled from its own signals."""
    return wiping_metrics(episode.evaluations, label_wiping(episode.signals, episode.geometry)[1])


# ------------------------------------------------------------------ declaration
def test_phases_and_corrective_subspaces_are_the_papers_table():
    for spec in (WIPE_ID, WIPE_OOD):
        assert spec.phase_names == ("pick", "approach", "wiping", "done")
        expected = np.zeros((4, 6))
        expected[WIPING, 2] = 1.0  # only wiping is force-critical, along z
        np.testing.assert_array_equal(spec.subspace_masks(), expected)
        assert [p.teacher is None for p in spec.phases] == [True, True, False, True]
        assert spec.metrics == ("wiping_score", "mean_normal_force", "over_pressure_ratio", "under_pressure_ratio")
    assert (WIPE_ID.env_name, WIPE_ID.gym_id) == ("Wiping", "Wiping-v0")
    assert (WIPE_OOD.env_name, WIPE_OOD.gym_id, WIPE_OOD.env_kwargs) == ("WipingOOD", "WipingOOD-v0", {"board_raise": 0.03})
    assert get_task("wipe-id") is WIPE_ID and get_task("wipe-ood") is WIPE_OOD
    assert WIPE_OOD.train_task == "wipe-id"  # the paper's protocol: trained on the ID demonstrations


def test_the_wiping_teacher_relieves_over_pressure_along_z_only():
    teacher = WIPE_ID.phases[WIPING].teacher
    over = teacher([4.0, -3.0, -30.0, 0.5, -0.4, 0.2])  # F_n = 30 N > 12 N, with lateral load and torques
    assert over[2] < 0.0  # -z_TCP: away from the board (TCP z points into it)
    np.testing.assert_array_equal(over[[0, 1, 3, 4, 5]], 0.0)
    assert teacher([0, 0, -5.0, 0, 0, 0])[2] > 0.0  # under-pressing: press further in
    assert teacher([0, 0, -12.0, 0, 0, 0])[2] == pytest.approx(0.0)  # at F_z* = -12 N: no correction
    wrench = np.array([0, 0, -30.0, 0, 0, 0])
    approach = WIPE_ID.mixed_teacher(wrench, WIPE_ID.one_hot("approach"), 1.0)
    np.testing.assert_array_equal(approach, 0.0)  # phase routing: no correction outside wiping
    np.testing.assert_array_equal(WIPE_ID.mixed_teacher(wrench, WIPE_ID.one_hot("wiping"), 0.0), 0.0)  # contact gate


def test_contact_probability_is_a_smooth_gate_on_the_force_magnitude():
    assert contact_prob_from_wrench(np.zeros(6)) < 0.02
    assert contact_prob_from_wrench([0, 0, -2.0, 0, 0, 0]) == pytest.approx(0.5)
    assert contact_prob_from_wrench([0, 0, -12.0, 0, 0, 0]) > 0.99


def test_gym_ids_build_the_state_mode_env():
    env = gym.make("phaforce_bench/Wiping-v0", obs_mode="state")
    obs, _ = env.reset(seed=SEED)
    assert obs["object_state"].shape == (10,)
    env.close()


# ------------------------------------------------------------------ environment
def test_bad_env_arguments_are_rejected_with_clear_errors():
    for bad in (-0.01, 0.2, float("nan")):
        with pytest.raises(ValueError, match="board_raise"):
            make(board_raise=bad)
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match="erase_force_threshold"):
            make(erase_force_threshold=bad)


def _board_pos(perceived):
    return np.concatenate((perceived["board_xy"], perceived["board_height"]))


def test_the_perceived_state_is_poses_and_the_erased_fraction_with_one_error_per_episode(id_env):
    id_env.reset(seed=SEED)
    perceived = id_env.perceived_state()
    assert list(perceived) == ["sponge_pos", "sponge_yaw", "board_xy", "board_height", "board_yaw", "erased_fraction"]
    geometry = id_env.task_geometry()
    err = _board_pos(perceived) - np.array(geometry["board_pos"])
    assert 0 < np.linalg.norm(err) < 0.02
    run(id_env, hold_action(id_env, 0.08), 3)
    np.testing.assert_allclose(_board_pos(id_env.perceived_state()) - geometry["board_pos"], err)  # drawn once
    id_env.reset(seed=SEED + 1)
    assert not np.allclose(_board_pos(id_env.perceived_state()), _board_pos(perceived))


def test_the_state_observation_shows_the_erased_fraction_and_leaves_out_the_board_height(id_env):
    obs = id_env.reset(seed=SEED)
    perceived = id_env.perceived_state()
    seen = np.concatenate([np.ravel(perceived[k]) for k in perceived if k != "board_height"])
    np.testing.assert_allclose(obs["object_state"], seen)
    assert obs["object_state"][-1] == 0.0
    id_env.erased[:12] = True  # what the cameras would show: a quarter of the cells gone
    assert id_env.object_state()[-1] == 0.25
    with_height = make("Wiping", observe_board_height=True)
    try:
        obs = with_height.reset(seed=SEED)
        np.testing.assert_allclose(obs["object_state"][5:8], _board_pos(with_height.perceived_state()))
    finally:
        with_height.close()


def test_wiping_ood_raises_the_board_3cm_and_changes_nothing_else(id_env, ood_env):
    id_obs, ood_obs = id_env.reset(seed=SEED), ood_env.reset(seed=SEED)
    g_id, g_ood = id_env.task_geometry(), ood_env.task_geometry()
    assert g_ood["board_pos"][2] - g_id["board_pos"][2] == pytest.approx(OOD_BOARD_RAISE, abs=1e-12)
    assert (g_id["board_raise"], g_ood["board_raise"]) == (0.0, OOD_BOARD_RAISE)
    for key in g_id:
        if key not in ("board_pos", "board_raise"):
            assert g_id[key] == g_ood[key], key
    assert g_id["board_pos"][:2] == g_ood["board_pos"][:2]
    p_id, p_ood = id_env.perceived_state(), ood_env.perceived_state()  # same draws, same errors
    np.testing.assert_allclose(_board_pos(p_ood) - _board_pos(p_id), [0, 0, OOD_BOARD_RAISE], atol=1e-12)
    for key in ("sponge_pos", "sponge_yaw", "board_xy", "board_yaw", "erased_fraction"):
        np.testing.assert_array_equal(p_id[key], p_ood[key])
    for key in ("tcp_pose", "gripper_width", "wrench", "object_state"):  # the raise is not observed
        np.testing.assert_array_equal(id_obs[key], ood_obs[key])


def test_wiping_with_the_board_raised_3cm_is_the_wipe_ood_episode_step_for_step(ood_env, demo):
    """What lets `run --sweep board_raise=...` read its 0.03 point from the Wipe-OOD evaluation (plan.sweep_aliases):
    Wiping(board_raise=0.03) and WipingOOD give the same episode for the same seed and actions, to the bit."""
    raised = make("Wiping", board_raise=OOD_BOARD_RAISE)
    try:
        for env in (raised, ood_env):
            env.reset(seed=SEED)
        for action in demo.actions:  # the ID demonstration open loop: grasp, carry, pressing the raised board
            (a, *_, info_a), (b, *_, info_b) = raised.step(action), ood_env.step(action)
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)
            assert info_a["evaluate"] == info_b["evaluate"]
    finally:
        raised.close()


def _press_sponge_on_board(env, extra_force):
    """Sponge lying at the board's centre, aligned with it, pushed down by `extra_force` N besides its weight."""
    env.reset(seed=SEED)
    g = env.task_geometry()
    yaw = g["board_yaw"]
    pos = np.array([g["board_pos"][0], g["board_pos"][1], g["board_pos"][2] + SPONGE_HALF_SIZE[2]])
    env.sim.data.set_joint_qpos(env.sponge.joints[0], np.concatenate((pos, quat_xyzw_to_wxyz(yaw_to_quat(yaw)))))
    env.sim.forward()
    hold = hold_action(env, 0.08)  # the arm stays high above
    run(env, hold, 12)
    env.sim.data.xfrc_applied[env.sponge_body_id, 2] = -extra_force
    try:
        run(env, hold, 12)
    finally:
        env.sim.data.xfrc_applied[env.sponge_body_id, 2] = 0.0
    return env.evaluate()


def test_a_light_touch_erases_nothing_a_firm_press_erases_the_cells_under_the_sponge(id_env):
    light = _press_sponge_on_board(id_env, 1.5)  # ~1.7 N with the sponge's weight, below the 3 N threshold
    assert 1.0 < light["normal_force"] < 3.0
    assert light["erased_fraction"] == 0.0
    firm = _press_sponge_on_board(id_env, 8.0)
    weight = id_env.sim.model.body_mass[id_env.sponge_body_id] * 9.81
    assert firm["normal_force"] == pytest.approx(8.0 + weight, rel=0.05)
    # The 8 x 5 cm footprint at the board's centre covers 4 x 2 cells of the 8 x 6 grid, and only those.
    assert firm["erased_fraction"] == pytest.approx(8 / 48)
    d = id_env.sim.data
    local = (id_env.marker_world - d.body_xpos[id_env.sponge_body_id]) @ d.body_xmat[id_env.sponge_body_id].reshape(3, 3)
    under = (np.abs(local[:, 0]) <= SPONGE_HALF_SIZE[0]) & (np.abs(local[:, 1]) <= SPONGE_HALF_SIZE[1])
    np.testing.assert_array_equal(id_env.erased, under)
    alpha = id_env.sim.model.geom_rgba[id_env.marker_geom_ids, 3]
    np.testing.assert_array_equal(alpha, np.where(under, 0.0, MARKER_RGBA[3]))  # what the cameras see
    id_env.reset(seed=SEED)
    assert not id_env.erased.any() and np.all(id_env.sim.model.geom_rgba[id_env.marker_geom_ids, 3] == MARKER_RGBA[3])


def _hold_sponge_lifted(env):
    """The sponge held between the pads, high above the board (placed kinematically, then settled)."""
    env.reset(seed=SEED)
    pos, quat = np.array([0.1, 0.1, 0.95]), np.array([1.0, 0.0, 0.0, 0.0])
    env.set_arm_to_tcp_pose(pos, quat)
    sponge = np.concatenate((pos - [0.0, 0.0, 0.009], [1.0, 0.0, 0.0, 0.0]))  # its 5 cm side across the pads
    env.sim.data.set_joint_qpos(env.sponge.joints[0], sponge)
    env.sim.data.qpos[env.finger_qpos_idx] = SPONGE_HALF_SIZE[1]  # pads on the sponge's faces
    env.sim.forward()
    env.controller.reset()
    run(env, hold_action(env, 0.0), 12)


def test_success_needs_half_the_cells_erased_the_sponge_held_and_lifted_off(id_env, demo):
    _hold_sponge_lifted(id_env)
    ev = id_env.evaluate()
    assert ev["sponge_grasped"] and ev["sponge_lifted"] and not ev["success"]  # nothing erased yet
    id_env.erased[:23] = True  # 23 / 48 < 50 %
    assert not id_env.evaluate()["success"]
    id_env.erased[:24] = True  # exactly half: success, with a partial score
    assert id_env.evaluate()["success"] and id_env.evaluate()["wiping_score"] == 0.5
    id_env.erased[:] = True
    assert id_env.evaluate()["success"] and id_env.evaluate()["wiping_score"] == 1.0
    # The sponge dropped: everything erased, but it is no longer held.
    run(id_env, hold_action(id_env, 0.08), 24)
    ev = id_env.evaluate()
    assert ev["wiping_score"] == 1.0 and not ev["sponge_grasped"] and not ev["success"]
    # Still pressing on the board (not lifted off) is not success yet; the expert's lift-off is.
    pressing = [e for e in demo.evaluations if e["erased_fraction"] >= 0.5 and e["normal_force"] > 5.0]
    assert pressing and all(e["sponge_grasped"] and not e["sponge_lifted"] and not e["success"] for e in pressing)
    assert demo.success and demo.evaluations[-1]["sponge_lifted"]


def test_over_pressing_raises_the_sponge_board_friction():
    assert [sliding_friction(f) for f in (0.0, 18.0, 25.0)] == [0.4, 0.4, 0.4]
    assert sliding_friction(32.5) == pytest.approx(1.0)
    assert sliding_friction(40.0) == sliding_friction(60.0) == pytest.approx(1.6)


def test_wiping_score_thresholds():
    assert [wiping_score(f) for f in (0.0, 0.49, 0.5, 0.94, 0.95, 1.0)] == [0, 0, 0.5, 0.5, 1, 1]


def test_episode_metrics_on_a_synthetic_sequence_give_the_hand_computed_ratios():
    forces = [0.0, 0.0, 1.0, 10.0, 20.0, 30.0, 2.0, 26.0, 12.0, 0.0]
    phases = [0, 1, 2, 2, 2, 2, 2, 2, 2, 3]  # 7 wiping steps: 1, 10, 20, 30, 2, 26, 12
    evaluations = [dict(normal_force=f, wiping_score=0.5) for f in forces]
    evaluations[-1]["wiping_score"] = 1.0
    m = wiping_metrics(evaluations, phases)
    assert m["wiping_score"] == 1.0
    assert m["mean_normal_force"] == pytest.approx(101.0 / 7)
    assert m["over_pressure_ratio"] == pytest.approx(2 / 7)  # 30, 26 > 25 N
    assert m["under_pressure_ratio"] == pytest.approx(2 / 7)  # 1, 2 < 2.5 N
    none = wiping_metrics(evaluations[:2], [0, 1])
    assert np.isnan(none["mean_normal_force"]) and none["wiping_score"] == 0.5
    with pytest.raises(ValueError, match="phase labels"):
        wiping_metrics(evaluations, phases[:-1])


# ------------------------------------------------------------------ expert and labeller
@pytest.mark.parametrize("seed", [501, 502])
def test_the_expert_wipes_the_board_clean_at_the_demonstrations_force(id_env, seed):
    ep = rollout_expert(id_env, WIPE_ID, seed)
    _check_expert_episode(ep)


def test_the_expert_at_seed_500_and_on_the_raised_board(demo, ood_env):
    _check_expert_episode(demo)
    _check_expert_episode(rollout_expert(ood_env, WIPE_OOD, SEED))  # the expert sees the board's height


def _check_expert_episode(ep):
    assert ep.success and ep.termination_reason == "expert_done"
    assert ep.evaluations[-1]["wiping_score"] == 1.0
    assert not any(e["unstable"] for e in ep.evaluations)
    assert np.all(np.diff(ep.expert_phase) >= 0) and set(ep.expert_phase) == {0, 1, 2, 3}
    m = own_metrics(ep)
    assert FORCE_TARGET_RANGE[0] < m["mean_normal_force"] < FORCE_TARGET_RANGE[1]  # the demonstrations: 18.3 N
    assert m["over_pressure_ratio"] < 0.35 and m["under_pressure_ratio"] < 0.05
    # Each stroke at its own force, as a teleoperator's wanders: Fast's teacher alpha_z (F_z* - F_z) then varies
    # over the demonstration frames, and its dependence on the wrench can be learned (at one regulated force,
    # 19 +- 0.9 N, the teacher was a constant and the learned corrector one too).
    normal = -ep.signals["wrench"][label_wiping(ep.signals, ep.geometry)[1] == WIPING, 2]
    assert normal.std() > 3.0


def test_the_labeller_agrees_with_the_experts_phase_from_recorded_signals_only(demo):
    signals = {k: demo.signals[k] for k in ("wrench", "tcp_pose", "gripper_width")}  # what teleop data has
    contact, phase = label_wiping(signals, demo.geometry)
    assert contact.shape == phase.shape == (demo.length,)
    assert label_agreement(WIPE_ID, demo) >= 0.95
    assert np.all(np.diff(phase) >= 0) and set(phase) == {0, 1, 2, 3}
    assert np.all(phase[contact == 1] == WIPING)  # board contact only while wiping
    assert contact[phase == WIPING].mean() > 0.95


def test_the_labeller_bridges_short_contact_dropouts_and_reopens_after_long_ones(demo):
    signals = {k: demo.signals[k].copy() for k in ("wrench", "tcp_pose", "gripper_width")}
    _, phase = label_wiping(signals, demo.geometry)
    wipe = np.flatnonzero(phase == WIPING)
    mid = wipe[len(wipe) // 2]
    signals["wrench"][mid:mid + 5, 2] = 0.0  # a 0.2 s dropout
    np.testing.assert_array_equal(label_wiping(signals, demo.geometry)[1], phase)
    signals["wrench"][mid:mid + 48, 2] = 0.0  # 2 s off the board: a re-approach
    relabelled = label_wiping(signals, demo.geometry)[1]
    assert np.all(relabelled[mid:mid + 48] == WIPE_ID.phase_index("approach"))
    assert relabelled[mid + 48] == WIPING


# ------------------------------------------------------------------ the OOD shift and the Fast mechanism
def test_the_demonstration_replayed_open_loop_on_the_raised_board_over_presses(ood_env, demo, schedule):
    """(a) What a policy that memorised the demonstration height does: sustained over-pressure (paper: DP 46 N)."""
    replay = replay_open_loop(ood_env, WIPE_OOD, demo.actions, schedule, seed=SEED)
    m = own_metrics(replay.episode)
    assert m["mean_normal_force"] > 25.0
    assert m["over_pressure_ratio"] > 0.5
    # Whether the over-pressed strokes stall depends on the demonstration's own stroke forces (10-28 N): over 20
    # seeds 6 replays of 20 still finish (`phaforce-bench validity --tasks wipe-ood`, BENCHMARKS.md), this one too.
    assert not any(e["unstable"] for e in replay.episode.evaluations)


def test_the_wiping_teacher_as_corrector_restores_the_target_force_on_the_raised_board(ood_env, demo, schedule):
    """(b) The same nominal trajectory, corrected by the phase-routed, contact-gated wiping teacher."""
    # Default integrator: it leaks only out of contact, so in contact it integrates the force error away.
    replay = replay_with_teacher(ood_env, WIPE_OOD, demo.actions, schedule, seed=SEED)
    m = own_metrics(replay.episode)
    assert abs(m["mean_normal_force"] - 12.0) < 5.0
    assert m["wiping_score"] == 1.0 and replay.episode.success
    np.testing.assert_array_equal(replay.delta_xi[:, [0, 1, 3, 4, 5]], 0.0)  # only z is corrected
    assert np.all(replay.delta_xi[schedule[:replay.episode.length] != WIPING] == 0.0)
    assert replay.offset[:, 2].min() < -0.025  # the offset absorbs most of the 3 cm
    assert not any(e["unstable"] for e in replay.episode.evaluations)


def test_replay_rejects_mismatched_inputs(ood_env, demo, schedule):
    with pytest.raises(ValueError, match="nominal_actions"):
        replay_with_teacher(ood_env, WIPE_OOD, demo.actions[:, :7], schedule, seed=SEED)
    with pytest.raises(ValueError, match="phase_schedule"):
        replay_with_teacher(ood_env, WIPE_OOD, demo.actions, schedule[:-1], seed=SEED)
    with pytest.raises(ValueError, match="phase_schedule"):
        replay_with_teacher(ood_env, WIPE_OOD, demo.actions, schedule + 4, seed=SEED)


def test_the_records_keep_the_distribution_of_f_n_while_wiping():
    from phaforce_bench.core.scoring import trial_histograms
    from phaforce_bench.core.registry import get_task
    from robosuite_tasks.wiping.constants import PHASES

    spec = get_task("wipe-id")
    forces = [3.0, 12.2, 12.7, 30.0, 99.0, 8.0]
    phases = [PHASES.index(p) for p in ("approach", "wiping", "wiping", "wiping", "wiping", "done")]
    counts = trial_histograms(spec, [{"normal_force": f} for f in forces], phases)["normal_force"]
    edges = spec.histograms["normal_force"]
    assert len(counts) == len(edges) - 1 and sum(counts) == 4  # the wiping steps only
    assert counts[12] == 2 and counts[30] == 1 and counts[-1] == 1  # 1 N bins; above 60 N in the last one
