"""Property and explicit tests of phaforce_bench.lib.geometry."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from phaforce_bench.lib import geometry as g

SETTINGS = settings(max_examples=50, deadline=None)
EYE4 = np.eye(4)
IDENTITY_Q = np.array([0.0, 0.0, 0.0, 1.0])

seeds = st.integers(0, 2**32 - 1)


def _gaussian(seed, shape, min_norm=1e-3):
    """Gaussian array whose last-axis vectors all have norm >= min_norm (no degenerate zeros)."""
    v = np.random.default_rng(seed).standard_normal(shape)
    v[np.linalg.norm(v, axis=-1) < min_norm] = min_norm
    return v


@st.composite
def unit_quats(draw, shape=()):
    """Unit quaternions: normalised gaussian 4-vectors, plus hypothesis' edge-case-rich floats."""
    if draw(st.booleans()):
        return g.quat_normalize(_gaussian(draw(seeds), shape + (4,)))
    n = int(np.prod(shape, dtype=int))
    vec = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 1e-3)
    q = np.array(draw(st.lists(vec, min_size=n, max_size=n)), dtype=float).reshape(shape + (4,))
    return g.quat_normalize(q)


@st.composite
def rotvecs(draw, max_angle=np.pi - 1e-6, shape=()):
    """Axis-angle vectors with angle in (0, max_angle)."""
    axis = _gaussian(draw(seeds), shape + (3,))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = draw(st.floats(1e-6, max_angle))
    return angle * axis


@st.composite
def twists(draw, max_angle=np.pi - 1e-3, scale=1.0):
    v = scale * _gaussian(draw(seeds), (3,))
    return np.concatenate([v, draw(rotvecs(max_angle=max_angle))])


def assert_same_rotation(q1, q2, atol=1e-9):
    """q and -q are the same rotation."""
    sign = np.where(np.sum(q1 * q2, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(q1, sign * q2, atol=atol)


def assert_proper_rotation(R, atol=1e-9):
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=atol)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=atol)


# ----------------------------------------------------------------- quaternions and matrices


@SETTINGS
@given(unit_quats(shape=(5, 3)))
def test_quat_mat_round_trip_recovers_quaternion_up_to_sign(q):
    R = g.quat_to_mat(q)
    assert R.shape == (5, 3, 3, 3)
    assert_proper_rotation(R)
    q_back = g.mat_to_quat(R)
    assert np.all(q_back[..., 3] >= 0)
    assert_same_rotation(q_back, q)
    np.testing.assert_allclose(g.quat_to_mat(q_back), R, atol=1e-12)


def test_quat_to_mat_matches_known_rotation_about_z():
    q = np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])  # +90 deg about z
    np.testing.assert_allclose(g.quat_to_mat(q), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


@pytest.mark.parametrize("axis", range(3))
def test_mat_to_quat_handles_half_turns(axis):
    R = -np.eye(3)
    R[axis, axis] = 1.0
    q = g.mat_to_quat(R)
    expected = np.zeros(4)
    expected[axis] = 1.0
    assert_same_rotation(q, expected, atol=1e-15)


@SETTINGS
@given(unit_quats(), unit_quats())
def test_quat_multiply_agrees_with_matrix_product(q1, q2):
    np.testing.assert_allclose(
        g.quat_to_mat(g.quat_multiply(q1, q2)), g.quat_to_mat(q1) @ g.quat_to_mat(q2), atol=1e-12
    )


@SETTINGS
@given(unit_quats(shape=(4,)))
def test_quat_inverse_times_quat_is_identity(q):
    q = 1.7 * q  # quat_inverse also inverts non-unit quaternions
    assert_same_rotation(g.quat_multiply(g.quat_inverse(q), q), np.broadcast_to(IDENTITY_Q, q.shape))
    np.testing.assert_allclose(g.quat_conjugate(q)[..., 3], q[..., 3])


# ----------------------------------------------------------------- slerp


@SETTINGS
@given(unit_quats(), unit_quats())
def test_slerp_hits_endpoints_and_halves_the_angle_at_midpoint(q0, q1):
    assert_same_rotation(g.quat_slerp(q0, q1, 0.0), q0)
    assert_same_rotation(g.quat_slerp(q0, q1, 1.0), q1)
    mid = g.quat_slerp(q0, q1, 0.5)
    full = g.quat_to_axis_angle(g.quat_multiply(q1, g.quat_conjugate(q0)))
    half = g.quat_to_axis_angle(g.quat_multiply(mid, g.quat_conjugate(q0)))
    # compare angles and the composed rotation, not vectors: at a relative angle of exactly pi
    # the axis-angle sign of `full` is arbitrary
    np.testing.assert_allclose(np.linalg.norm(half), np.linalg.norm(full) / 2, atol=1e-9)
    np.testing.assert_allclose(g.so3_exp(2 * half), g.so3_exp(full), atol=1e-9)


def test_slerp_takes_the_short_path_and_broadcasts_t():
    q0 = IDENTITY_Q
    q1 = -g.axis_angle_to_quat([0.0, 0.0, 0.4])  # same rotation as +0.4 rad about z, other hemisphere
    out = g.quat_slerp(q0, q1, np.array([0.0, 0.25, 1.0]))
    assert out.shape == (3, 4)
    np.testing.assert_allclose(g.quat_to_axis_angle(out), [[0, 0, 0], [0, 0, 0.1], [0, 0, 0.4]], atol=1e-12)


def test_slerp_of_identical_quaternions_is_constant():
    q = g.axis_angle_to_quat([0.1, -0.2, 0.3])
    np.testing.assert_allclose(g.quat_slerp(q, q, 0.3), q, atol=1e-15)


# ----------------------------------------------------------------- SO(3) exp / log


@SETTINGS
@given(rotvecs(shape=(6,)))
def test_so3_log_inverts_so3_exp_below_pi(w):
    R = g.so3_exp(w)
    assert_proper_rotation(R)
    np.testing.assert_allclose(g.so3_log(R), w, atol=1e-9)


@SETTINGS
@given(rotvecs())
def test_axis_angle_quat_round_trip_and_matches_so3_exp(w):
    q = g.axis_angle_to_quat(w)
    np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-14)
    np.testing.assert_allclose(g.quat_to_mat(q), g.so3_exp(w), atol=1e-12)
    np.testing.assert_allclose(g.quat_to_axis_angle(q), w, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 1e-5, 9.9e-3, 1.01e-2])
def test_so3_exp_and_log_are_accurate_near_zero(angle):
    w = angle * np.array([0.6, -0.8, 0.0])
    R = g.so3_exp(w)
    R_ref = np.eye(3) + g._skew(w) + 0.5 * g._skew(w) @ g._skew(w)  # second-order series
    np.testing.assert_allclose(R, R_ref, atol=1e-15 + angle**3)
    np.testing.assert_allclose(g.so3_log(R), w, atol=1e-15, rtol=1e-9)
    np.testing.assert_allclose(g.quat_to_axis_angle(g.axis_angle_to_quat(w)), w, atol=1e-15, rtol=1e-9)
    np.testing.assert_allclose(g.se3_log(g.se3_exp(np.r_[1.0, 2.0, 3.0, w])), np.r_[1.0, 2.0, 3.0, w], atol=1e-12)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, -2, 3]])
def test_so3_log_of_exact_half_turn_has_angle_pi_and_right_axis(axis):
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    R = 2 * np.outer(n, n) - np.eye(3)  # rotation of exactly pi about n
    w = g.so3_log(R)
    np.testing.assert_allclose(np.linalg.norm(w), np.pi, atol=1e-12)
    np.testing.assert_allclose(np.abs(w @ n), np.pi, atol=1e-12)  # axis up to sign
    np.testing.assert_allclose(g.so3_exp(w), R, atol=1e-12)
    np.testing.assert_allclose(g.so3_exp(g.quat_to_axis_angle(g.mat_to_quat(R))), R, atol=1e-12)


@pytest.mark.parametrize("eps", [1e-3, 1e-6, 1e-9])
def test_so3_log_just_below_pi_keeps_the_sign_of_the_axis(eps):
    w = (np.pi - eps) * np.array([2.0, -1.0, 2.0]) / 3
    np.testing.assert_allclose(g.so3_log(g.so3_exp(w)), w, atol=1e-9)


# ----------------------------------------------------------------- 6D rotation


@SETTINGS
@given(unit_quats(shape=(7,)))
def test_rot6d_round_trip_recovers_rotation(q):
    R = g.quat_to_mat(q)
    d6 = g.mat_to_rot6d(R)
    assert d6.shape == (7, 6)
    np.testing.assert_allclose(d6, np.concatenate([R[..., :, 0], R[..., :, 1]], -1))
    np.testing.assert_allclose(g.rot6d_to_mat(d6), R, atol=1e-12)
    assert_same_rotation(g.rot6d_to_quat(g.quat_to_rot6d(q)), q)


def test_rot6d_layout_is_first_two_columns():
    R = np.arange(9.0).reshape(3, 3)
    np.testing.assert_array_equal(g.mat_to_rot6d(R), [R[0, 0], R[1, 0], R[2, 0], R[0, 1], R[1, 1], R[2, 1]])


@SETTINGS
@given(unit_quats(shape=(5,)), seeds, st.floats(0.01, 0.5), st.floats(0.2, 5.0))
def test_rot6d_to_mat_of_perturbed_vector_is_proper_rotation(q, seed, noise, scale):
    d6 = scale * g.quat_to_rot6d(q) + noise * np.random.default_rng(seed).standard_normal((5, 6))
    R = g.rot6d_to_mat(d6)
    assert_proper_rotation(R)
    first = d6[..., :3] / np.linalg.norm(d6[..., :3], axis=-1, keepdims=True)
    np.testing.assert_allclose(R[..., :, 0], first, atol=1e-12)  # Gram-Schmidt keeps column 1's direction


# ----------------------------------------------------------------- SE(3)


@SETTINGS
@given(unit_quats(shape=(3,)), unit_quats(shape=(3,)), seeds)
def test_se3_compose_and_inverse_agree_with_numpy(q1, q2, seed):
    p1, p2 = np.random.default_rng(seed).standard_normal((2, 3, 3))
    T1, T2 = g.pose_to_mat(p1, q1), g.pose_to_mat(p2, q2)
    np.testing.assert_allclose(g.se3_compose(T1, T2), T1 @ T2, atol=1e-12)
    np.testing.assert_allclose(g.se3_inverse(T1), np.linalg.inv(T1), atol=1e-12)
    np.testing.assert_allclose(g.se3_compose(T1, g.se3_inverse(T1)), np.broadcast_to(EYE4, T1.shape), atol=1e-12)


@SETTINGS
@given(unit_quats(shape=(2, 3)), unit_quats(shape=(2, 3)), seeds)
def test_pose_compose_and_inverse_agree_with_matrices(q1, q2, seed):
    p1, p2 = np.random.default_rng(seed).standard_normal((2, 2, 3, 3))
    p, q = g.pose_compose(p1, q1, p2, q2)
    np.testing.assert_allclose(g.pose_to_mat(p, q), g.se3_compose(g.pose_to_mat(p1, q1), g.pose_to_mat(p2, q2)), atol=1e-12)
    pi, qi = g.pose_inverse(p1, q1)
    np.testing.assert_allclose(g.pose_to_mat(pi, qi), g.se3_inverse(g.pose_to_mat(p1, q1)), atol=1e-12)
    p_back, q_back = g.mat_to_pose(g.pose_to_mat(p1, q1))
    np.testing.assert_allclose(p_back, p1)
    assert_same_rotation(q_back, q1)


@SETTINGS
@given(twists(scale=2.0))
def test_se3_log_inverts_se3_exp(xi):
    T = g.se3_exp(xi)
    assert_proper_rotation(T[:3, :3])
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
    np.testing.assert_allclose(g.se3_log(T), xi, atol=1e-8)


def test_se3_exp_of_pure_rotation_about_offset_axis_is_screw_motion():
    # Rotating pi/2 about z with v = -w x r (axis through r = (1, 0, 0)) moves the origin onto (1, -1, 0).
    w = np.array([0.0, 0.0, np.pi / 2])
    v = -np.cross(w, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(g.se3_exp(np.r_[v, w])[:3, 3], [1.0, -1.0, 0.0], atol=1e-12)


@SETTINGS
@given(twists(), st.floats(1e-4, 1e-2))
def test_twist_increment_agrees_with_se3_exp_to_second_order(xi, scale):
    xi = scale * xi / np.linalg.norm(xi)
    diff = g.twist_to_pose_increment(xi) - g.se3_exp(xi)
    np.testing.assert_array_equal(diff[:3, :3], 0.0)  # same rotation
    assert np.max(np.abs(diff)) <= 0.5 * scale**2  # |w x v| / 2 <= |xi|^2 / 4
    np.testing.assert_allclose(diff[:3, 3], -0.5 * np.cross(xi[3:], xi[:3]), atol=scale**3)


@pytest.mark.parametrize("channel", range(6))
def test_one_hot_twist_increment_moves_only_the_selected_axis(channel):
    xi = np.zeros(6)
    xi[channel] = 0.3
    T = g.twist_to_pose_increment(xi)
    if channel < 3:
        np.testing.assert_array_equal(T[:3, :3], np.eye(3))
        np.testing.assert_array_equal(T[:3, 3], xi[:3])
    else:
        np.testing.assert_array_equal(T[:3, 3], 0.0)
        np.testing.assert_allclose(g.so3_log(T[:3, :3]), xi[3:], atol=1e-15)
        axis = channel - 3
        np.testing.assert_allclose(T[:3, axis], np.eye(3)[axis], atol=1e-15)  # rotation axis stays fixed


def test_twist_increment_is_batched():
    xi = np.random.default_rng(0).standard_normal((4, 2, 6))
    T = g.twist_to_pose_increment(xi)
    assert T.shape == (4, 2, 4, 4)
    np.testing.assert_allclose(T[1, 1], g.twist_to_pose_increment(xi[1, 1]))


# ----------------------------------------------------------------- controller error


def test_pose_error_is_zero_at_identity():
    np.testing.assert_array_equal(g.pose_error(np.zeros(3), IDENTITY_Q, np.zeros(3), IDENTITY_Q), np.zeros(6))


@SETTINGS
@given(unit_quats(), seeds, st.floats(1e-6, 0.1))
def test_pose_error_equals_the_applied_world_frame_offset(q_cur, seed, size):
    rng = np.random.default_rng(seed)
    p_cur = rng.standard_normal(3)
    offset = size * rng.standard_normal(6) / np.sqrt(6)
    q_tgt = g.quat_multiply(g.axis_angle_to_quat(offset[3:]), q_cur)  # world-frame rotation offset
    err = g.pose_error(p_cur + offset[:3], q_tgt, p_cur, q_cur)
    np.testing.assert_allclose(err, offset, atol=1e-12)


def test_pose_error_broadcasts_over_batches():
    q = g.axis_angle_to_quat(np.random.default_rng(1).standard_normal((5, 3)) * 0.1)
    err = g.pose_error(np.zeros(3), IDENTITY_Q, np.ones((5, 3)), q)
    assert err.shape == (5, 6)


# ----------------------------------------------------------------- validate_quat


@pytest.mark.parametrize(
    "bad, fragment",
    [
        ([0.0, np.nan, 0.0, 1.0], "nan"),
        ([0.0, 0.0, 0.0, 0.0], "0."),
        ([0.0, 0.0, 0.0, 1.5], "1.5"),
        ([0.0, 0.0, 1.0], "(3,)"),
        ([[0.0, 0.0, 1.0, 0.0, 0.0]], "(1, 5)"),
        ([0.0, np.inf, 0.0, 1.0], "inf"),
    ],
)
def test_validate_quat_rejects_bad_input_naming_it_and_its_value(bad, fragment):
    with pytest.raises(ValueError) as info:
        g.validate_quat(bad, name="target_quat")
    message = str(info.value)
    assert "target_quat" in message
    assert fragment in message
    assert "(x, y, z, w)" in message or "finite" in message


def test_validate_quat_normalises_slightly_non_unit_quaternions():
    q = g.validate_quat([0.0, 0.0, 0.0, 1.005])
    np.testing.assert_allclose(q, IDENTITY_Q)
    batch = g.validate_quat(np.tile([0.6, 0.0, 0.0, 0.8], (3, 2, 1)) * 0.995)
    np.testing.assert_allclose(np.linalg.norm(batch, axis=-1), 1.0)


def test_validate_quat_rejects_a_single_bad_entry_in_a_batch():
    q = np.tile(IDENTITY_Q, (4, 1))
    q[2] = [0.0, 0.0, 0.0, 1.2]
    with pytest.raises(ValueError, match="1.2"):
        g.validate_quat(q)


# ----------------------------------------------------------------- policy actions


@SETTINGS
@given(unit_quats(shape=(2, 16)), seeds)
def test_action8_action10_round_trip_on_batches(q, seed):
    rng = np.random.default_rng(seed)
    a8 = np.concatenate([rng.standard_normal((2, 16, 3)), q, rng.uniform(0, 0.08, (2, 16, 1))], -1)
    a10 = g.action8_to_action10(a8)
    assert a10.shape == (2, 16, 10)
    np.testing.assert_array_equal(a10[..., :3], a8[..., :3])
    np.testing.assert_array_equal(a10[..., 9], a8[..., 7])
    back = g.action10_to_action8(a10)
    assert back.shape == (2, 16, 8)
    np.testing.assert_allclose(back[..., :3], a8[..., :3])
    np.testing.assert_allclose(back[..., 7], a8[..., 7])
    assert_same_rotation(back[..., 3:7], q)
    assert np.all(back[..., 6] >= 0)


def test_all_outputs_are_float64():
    q32 = np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32)
    assert g.quat_to_mat(q32).dtype == np.float64
    assert g.so3_exp(np.zeros(3, np.float32)).dtype == np.float64
    assert g.action8_to_action10(np.zeros(8, np.float32) + np.r_[0, 0, 0, 0, 0, 0, 1, 0]).dtype == np.float64


# --------------------------------------------------------------------------- yaw helpers
def test_yaw_quaternions_are_rotations_about_world_z_and_the_downward_tcp_turned_by_yaw():
    yaw = np.array([-3.0, -0.4, 0.0, 0.7, 2.5])
    np.testing.assert_allclose(g.yaw_to_quat(yaw), g.axis_angle_to_quat(np.outer(yaw, [0.0, 0.0, 1.0])), atol=1e-15)
    home = np.array([1.0, 0.0, 0.0, 0.0])  # Rx(pi): TCP z pointing down
    for y in yaw:  # Rz(yaw) Rx(pi), exactly as the product computes it
        np.testing.assert_array_equal(g.tcp_down_quat(y), g.quat_multiply(g.yaw_to_quat(y), home))
    np.testing.assert_array_equal(g.quat_to_mat(g.tcp_down_quat(0.3))[:, 2], g.quat_to_mat(home)[:, 2])
    np.testing.assert_array_equal(g.quat_xyzw_to_wxyz([0.1, 0.2, 0.3, 0.4]), [0.4, 0.1, 0.2, 0.3])


def test_a_half_turn_symmetric_angle_wraps_to_minus_half_pi_up_to_half_pi():
    angles = np.linspace(-7.0, 7.0, 101)
    wrapped = g.wrap_half_turn(angles)
    assert np.all((-np.pi / 2 <= wrapped) & (wrapped < np.pi / 2))
    np.testing.assert_allclose(np.cos(2 * wrapped), np.cos(2 * angles), atol=1e-12)  # the same up to a half turn
    assert g.wrap_half_turn(np.pi / 2) == pytest.approx(-np.pi / 2)


@settings(max_examples=60, deadline=None)
@given(unit_quats(), unit_quats(), st.integers(0, 2**31 - 1))
def test_actions_in_the_frame_of_a_pose_round_trip_exactly(q_ref, q_a, seed):
    """The relative action frame: a chunk expressed in the latest TCP pose's frame and mapped back with
    that pose is the chunk again, the width untouched; the reference itself becomes the identity."""
    from phaforce_bench.lib.geometry import actions_from_frame, actions_in_frame

    rng = np.random.default_rng(seed)
    ref = np.concatenate([rng.normal(0, 0.5, 3), q_ref])
    chunk = np.concatenate([rng.normal(0, 0.5, (16, 3)), np.tile(q_a, (16, 1)), rng.uniform(0, 0.1, (16, 1))], -1)
    rel = actions_in_frame(chunk, ref)
    back = actions_from_frame(rel, ref)
    np.testing.assert_allclose(back[:, :3], chunk[:, :3], atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(back[:, 3:7] * chunk[:, 3:7], -1)), 1.0, atol=1e-9)  # q and -q: one
    np.testing.assert_array_equal(rel[:, 7], chunk[:, 7])
    own = actions_in_frame(np.concatenate([ref, [0.05]]), ref)
    np.testing.assert_allclose(own[:3], 0.0, atol=1e-9)
    np.testing.assert_allclose(abs(own[6]), 1.0, atol=1e-9)


def test_a_relative_chunk_moves_with_the_reference_pose():
    """The same relative chunk under a reference 3 cm higher is the same world chunk 3 cm higher (a pure
    translation of the reference translates every action), and a yawed reference turns the chunk about it."""
    from phaforce_bench.lib.geometry import actions_from_frame, tcp_down_quat, yaw_to_quat

    ref = np.concatenate([[0.5, 0.0, 0.2], tcp_down_quat(0.0)])
    rel = np.array([[0.01, 0.02, 0.03, 0, 0, 0, 1, 0.06], [0.0, -0.01, 0.05, *yaw_to_quat(0.2), 0.02]])
    world = actions_from_frame(rel, ref)
    higher = actions_from_frame(rel, ref + np.array([0, 0, 0.03, 0, 0, 0, 0]))
    np.testing.assert_allclose(higher[:, :3] - world[:, :3], [[0, 0, 0.03]] * 2, atol=1e-12)
    np.testing.assert_allclose(higher[:, 3:], world[:, 3:], atol=1e-12)
    np.testing.assert_allclose(world[0, :3], ref[:3] + g.quat_to_mat(ref[3:]) @ rel[0, :3], atol=1e-12)
