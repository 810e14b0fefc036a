"""The slow-fast executor: planner rate, latency matching, Fast composition on SE(3)."""

import numpy as np
import pytest

from phaforce_bench.core.executor import ExecutorConfig, SlowFastActor, run_episode
from phaforce_bench.core.fast import compose_residual
from phaforce_bench.core.policy import Chunk, FastOutput, Policy, PolicyConfig
from phaforce_bench.core.registry import get_task

SPEC = get_task("table-press")


class ChunkPolicy(Policy):
    """Plans chunks that hold the current pose; remembers every chunk it planned."""

    name = "test-chunks"

    def __init__(self, corrector=None):
        super().__init__(PolicyConfig(obs_mode="state"), {})
        self.corrector, self.chunks = corrector, []
        self.has_corrector = corrector is not None

    def plan(self, obs_seq):
        pose = obs_seq["proprio"][-1]
        assert obs_seq["proprio"].shape == (2, 9) and obs_seq["wrench_hist"].shape == (2, 36, 6)  # no width
        chunk = np.tile(np.array([*pose[:3], 1.0, 0.0, 0.0, 0.0, 0.0]), (16, 1))
        chunk[:, 0] += 1e-4 * np.arange(16)  # each index is distinguishable
        self.chunks.append(chunk)
        return chunk

    def correct(self, obs, slow_action, chunk_index, chunk):
        return self.corrector(obs, slow_action, chunk_index)


@pytest.fixture(scope="module")
def env():
    return SPEC.make_env("state")


def test_the_planner_runs_at_6hz_and_each_fresh_chunk_drops_its_first_L_steps(env):
    policy = ChunkPolicy()
    _, rec = run_episode(env, SPEC, policy, seed=0, max_steps=24)
    assert rec["plan_step"] == list(range(0, 24, 4))  # f_s = f_c / 4
    L = 3
    assert rec["chunk_index"][:L] == [-1] * L  # no chunk yet: hold the start pose
    # every chunk takes over L steps after it was planned, at index L: the first L steps are discarded
    assert rec["chunk_index"][L:] == [L, L + 1, L + 2, L + 3] * 5 + [L]
    for t in range(L, 24):
        planned_at = (t - L) // 4 * 4
        np.testing.assert_array_equal(rec["slow_action"][t], policy.chunks[planned_at // 4][t - planned_at])


def test_latency_zero_executes_every_chunk_from_its_first_step(env):
    _, rec = run_episode(env, SPEC, ChunkPolicy(), seed=0, config=ExecutorConfig(latency_steps=0), max_steps=12)
    assert rec["chunk_index"] == [0, 1, 2, 3] * 3


def test_a_fast_residual_is_integrated_and_composed_on_the_slow_pose_in_the_tcp_frame(env):
    step = np.array([0.0, 0.0, 1e-4, 0.0, 0.0, 0.0])  # +z of the (downward) TCP each step
    policy = ChunkPolicy(lambda obs, slow, k: FastOutput(delta_xi=step, contact_prob=1.0))
    _, rec = run_episode(env, SPEC, policy, seed=0, max_steps=10)
    for t in range(10):
        offset = (t + 1) * step  # in contact: a pure integral
        np.testing.assert_allclose(rec["offset"][t], offset, atol=1e-12)
        np.testing.assert_allclose(rec["executed_action"][t], compose_residual(rec["slow_action"][t], offset), atol=1e-12)
    assert rec["executed_action"][-1][2] < rec["slow_action"][-1][2]  # +z_TCP is down in the world


def test_the_corrector_sees_the_slow_pose_with_its_standing_offset_the_pose_commanded_before_its_correction(env):
    # In the demonstrations a corrector trains on there is no offset: the command it sees is the one executed.
    step = np.array([0.0, 0.0, 1e-4, 0.0, 0.0, 0.0])
    seen = []
    policy = ChunkPolicy(lambda obs, slow, k: seen.append(np.array(slow))
                         or FastOutput(delta_xi=step, contact_prob=1.0))
    _, rec = run_episode(env, SPEC, policy, seed=0, max_steps=8)
    np.testing.assert_array_equal(seen[0], rec["slow_action"][0])  # no offset yet: the bare slow pose
    for t in range(1, 8):
        np.testing.assert_allclose(seen[t], compose_residual(rec["slow_action"][t], rec["offset"][t - 1]), atol=1e-12)
        assert seen[t][2] < rec["slow_action"][t][2]  # the standing offset (down) is in what it sees


def test_an_absolute_fast_action_replaces_the_slow_one(env):
    policy = ChunkPolicy(lambda obs, slow, k: FastOutput(action=np.asarray(slow) + [0, 0, 0.01, 0, 0, 0, 0, 0]))
    _, rec = run_episode(env, SPEC, policy, seed=0, max_steps=6)
    np.testing.assert_allclose(np.array(rec["executed_action"])[:, 2] - np.array(rec["slow_action"])[:, 2], 0.01)


def test_a_latency_longer_than_the_chunk_is_refused():
    with pytest.raises(ValueError, match="exceed the chunk horizon"):
        SlowFastActor(ChunkPolicy(), SPEC, ExecutorConfig(latency_steps=14))
    with pytest.raises(ValueError, match="plan_freq"):
        ExecutorConfig(plan_freq=5)


class NoisyPolicy(ChunkPolicy):
    """Draws its chunk offsets from torch's global RNG, as a diffusion sampler does."""

    def plan(self, obs_seq):
        import torch

        chunk = super().plan(obs_seq)
        chunk[:, :3] += 1e-3 * torch.randn(16, 3).double().numpy()
        return chunk


def test_an_episode_is_reproducible_from_its_seed_and_leaves_the_callers_rng_alone(env):
    import torch

    torch.manual_seed(123)
    before = torch.randn(3)
    torch.manual_seed(123)
    runs = [run_episode(env, SPEC, NoisyPolicy(), seed=s, max_steps=12)[0].actions for s in (5, 5, 6)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.allclose(runs[0], runs[2])
    np.testing.assert_array_equal(torch.randn(3), before)


class PayloadPolicy(ChunkPolicy):
    """Tags each chunk with the control step it was planned at; records what correct() receives."""

    def __init__(self):
        super().__init__(corrector=lambda obs, slow, k: None)
        self.t, self.seen = 0, []

    def plan(self, obs_seq):
        chunk = Chunk(super().plan(obs_seq), payload=self.t)
        self.t += 4
        return chunk

    def correct(self, obs, slow_action, chunk_index, chunk):
        self.seen.append((None if chunk is None else chunk.payload, chunk_index))
        if chunk is not None:
            np.testing.assert_array_equal(slow_action, chunk.actions[chunk_index])
        return None


def test_correct_receives_the_payload_of_the_chunk_executing_after_latency_matching(env):
    policy = PayloadPolicy()
    run_episode(env, SPEC, policy, seed=0, config=ExecutorConfig(latency_steps=3), max_steps=16)
    # Steps 0-2 hold the start pose (no chunk yet); from step 3 the chunk planned at p executes at
    # index t - p, and the chunk planned at 4 takes over only at step 7, when it arrives.
    assert policy.seen[:3] == [(None, -1)] * 3
    for t, (payload, k) in enumerate(policy.seen[3:], start=3):
        assert payload == 4 * ((t - 3) // 4) and k == t - payload


def test_a_policy_commanding_levels_executes_only_the_tasks_declared_gripper_levels(env):
    from dataclasses import replace

    class HalfOpen(ChunkPolicy):  # plans a width between the levels
        def plan(self, obs_seq):
            chunk = super().plan(obs_seq)
            chunk[:, 7] = np.linspace(0.0, 0.1, 16)
            return chunk

    policy = HalfOpen()
    policy.config = replace(policy.config, gripper_command="levels")
    with pytest.raises(ValueError, match="declares none"):
        run_episode(env, SPEC, policy, seed=0, max_steps=4)
    spec = replace(SPEC, gripper_levels=(0.08, 0.0))
    _, rec = run_episode(env, spec, policy, seed=0, config=ExecutorConfig(latency_steps=0), max_steps=8)
    assert {round(a[7], 6) for a in rec["executed_action"]} <= {0.08, 0.0}
    slow = np.array(rec["slow_action"])[:, 7]
    np.testing.assert_array_equal(np.array(rec["executed_action"])[:, 7], np.where(slow > 0.04, 0.08, 0.0))


def test_the_start_hold_keeps_a_held_object_squeezed_and_an_empty_gripper_where_it_is():
    """Before the first chunk arrives the gripper keeps the grip the episode starts with: the plug-in tasks start
    with the plug squeezed (commanding its measured opening released it: it slid 17 mm in the fingers)."""
    usb = get_task("usb")
    env = usb.make_env("state")
    try:
        policy = ChunkPolicy()
        episode, rec = run_episode(env, usb, policy, seed=1001, max_steps=3)
        assert all(a[7] == min(usb.gripper_levels) for a in rec["executed_action"])  # closed on the plug
        assert max(e["in_hand_shift"] for e in episode.evaluations) < 1e-3  # m: it has not slipped
        assert usb.failure_mode(episode.evaluations, None) is not None  # (a failed trial: it has a mode)
    finally:
        env.close()
    actor = SlowFastActor(ChunkPolicy(), get_task("drawer"))
    actor.reset({"tcp_pose": np.array([0.4, 0, 1.0, 1.0, 0, 0, 0]), "gripper_width": np.array([0.05])})
    assert actor.hold[7] == 0.05  # not holding anything (open wider than held_below): its opening, unchanged


def test_shifted_perception_lowers_what_the_actor_sees_and_raises_its_commands_back():
    from phaforce_bench.core.executor import ShiftedPerception

    class Seeing:
        phase = "wiping"

        def __init__(self):
            self.seen = []

        def reset(self, obs):
            self.seen.append(obs)

        def act(self, obs):
            self.seen.append(obs)
            return np.concatenate((obs["tcp_pose"][:3], [0, 0, 0, 1], [0.02]))

    inner = Seeing()
    shifts = iter([0.0, 0.03])
    actor = ShiftedPerception(inner, lambda: (lambda obs: next(shifts)), object_height_dims=(2,))
    obs = {"tcp_pose": np.array([0.1, 0.2, 0.9, 0, 0, 0, 1.0]), "object_state": np.array([0.1, 0.2, 0.85, 1.0]),
           "wrench": np.ones(6)}
    actor.reset(obs)
    action = actor.act(obs)
    assert inner.seen[0]["tcp_pose"][2] == 0.9  # a zero shift: as measured
    seen = inner.seen[1]
    assert np.isclose(seen["tcp_pose"][2], 0.87) and np.isclose(seen["object_state"][2], 0.82)
    assert seen["object_state"][3] == 1.0 and seen["tcp_pose"][0] == 0.1 and seen["wrench"] is obs["wrench"]
    assert np.isclose(action[2], 0.9)  # the command raised back into the real frame
    assert obs["tcp_pose"][2] == 0.9 and obs["object_state"][2] == 0.85  # the env's observation is not touched
    assert actor.phase == "wiping"  # the actor's attributes show through


def test_the_board_is_perceived_at_the_demonstrations_height_only_over_it_after_the_first_close():
    from phaforce_bench.app.diag.wiping import board_at_demo_height

    class Env:
        def task_geometry(self):
            return {"board_raise": 0.03, "board_pos": [0.5, 0.0, 0.81], "board_yaw": np.pi / 2,
                    "board_half_size": [0.14, 0.10]}

    shift = board_at_demo_height(Env(), held_below=0.065)()
    over, off = [0.5, 0.12], [0.5, 0.3]  # yawed by 90 degrees: world y is the board's -x, half-size 0.14
    obs = lambda xy, width: {"tcp_pose": np.array([*xy, 1.0, 0, 0, 0, 1]), "gripper_width": np.array([width])}
    assert shift(obs(over, 0.08)) == 0.0  # the arm starts over the board, before any grasp
    assert shift(obs(off, 0.05)) == 0.0  # the grasp, off the board
    assert shift(obs(over, 0.05)) == 0.03 and shift(obs(over, 0.08)) == 0.03  # latched from the first close
    assert shift(obs(off, 0.05)) == 0.0
