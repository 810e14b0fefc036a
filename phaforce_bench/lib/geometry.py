"""Pose utilities shared by the controller, the executor and the policies' action conversion.

Pure numpy. Every function is batched over leading dimensions ``...`` and returns float64
(inputs are converted with ``np.asarray(x, dtype=np.float64)``).

Conventions
-----------
* Quaternions are ``(x, y, z, w)`` -- robosuite's and scipy's order -- and unit norm.
  ``q`` and ``-q`` are the same rotation; ``mat_to_quat`` returns the canonical one with ``w >= 0``.
* 6D rotation (Zhou et al. 2019, "On the Continuity of Rotation Representations") is the first
  two COLUMNS of ``R`` flattened as ``[R00, R10, R20, R01, R11, R21]``; ``rot6d_to_mat`` maps any
  (non-degenerate) 6-vector back to a rotation by Gram-Schmidt.
* Poses are 4x4 homogeneous matrices ``T = [[R, p], [0, 1]]`` or ``(pos(3), quat(4))`` pairs.
  A "pose7" is the concatenation ``(x, y, z, qx, qy, qz, qw)``.
* A twist ``xi = (v_x, v_y, v_z, w_x, w_y, w_z)``: translation first, rotation (axis-angle
  vector) second -- the channel order x y z roll pitch yaw of the PhaForce paper.
* Axis-angle vectors ``omega = theta * axis`` have ``theta = |omega|``; logs return ``theta`` in [0, pi].
"""

from __future__ import annotations

import numpy as np

# Below this angle the closed forms lose precision (catastrophic cancellation); use Taylor series.
_SMALL_ANGLE = 1e-2


def _f64(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def _skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) matrix with skew(a) @ b == cross(a, b)."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], -1), np.stack([z, o, -x], -1), np.stack([-y, x, o], -1)], -2)


def _vee(M: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3): (M21, M02, M10), the inverse of _skew on skew matrices."""
    return np.stack([M[..., 2, 1], M[..., 0, 2], M[..., 1, 0]], -1)


def _so3_coeffs(theta: np.ndarray):
    """(...,) -> A = sin(t)/t, B = (1-cos(t))/t^2, C = (t-sin(t))/t^3, each (...,), stable at t = 0."""
    small = theta < _SMALL_ANGLE
    t = np.where(small, 1.0, theta)  # safe denominator; the small branch is selected below
    t2 = theta * theta
    A = np.where(small, 1 - t2 / 6 + t2 * t2 / 120, np.sin(t) / t)
    B = np.where(small, 0.5 - t2 / 24 + t2 * t2 / 720, 2 * np.sin(t / 2) ** 2 / t**2)
    C = np.where(small, 1 / 6 - t2 / 120 + t2 * t2 / 5040, (t - np.sin(t)) / t**3)
    return A, B, C


# --------------------------------------------------------------------------- quaternions


def quat_normalize(q) -> np.ndarray:
    """Unit quaternion q / |q|.  (..., 4) -> (..., 4)."""
    q = _f64(q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_multiply(q1, q2) -> np.ndarray:
    """Hamilton product q1 * q2 (rotation q2 first, then q1), xyzw.  (..., 4), (..., 4) -> (..., 4)."""
    q1, q2 = _f64(q1), _f64(q2)
    x1, y1, z1, w1 = np.moveaxis(q1, -1, 0)
    x2, y2, z2, w2 = np.moveaxis(q2, -1, 0)
    return np.stack(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ],
        -1,
    )


def quat_conjugate(q) -> np.ndarray:
    """(-x, -y, -z, w).  (..., 4) -> (..., 4)."""
    q = _f64(q)
    return np.concatenate([-q[..., :3], q[..., 3:]], -1)


def quat_inverse(q) -> np.ndarray:
    """conj(q) / |q|^2 (equals the conjugate for unit q).  (..., 4) -> (..., 4)."""
    q = _f64(q)
    return quat_conjugate(q) / np.sum(q * q, axis=-1, keepdims=True)


def quat_to_mat(q) -> np.ndarray:
    """Rotation matrix of q (q need not be exactly unit: uses 2/|q|^2).  (..., 4) -> (..., 3, 3)."""
    q = _f64(q)
    x, y, z, w = np.moveaxis(q, -1, 0)
    s = 2.0 / np.sum(q * q, axis=-1)
    return np.stack(
        [
            np.stack([1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)], -1),
            np.stack([s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)], -1),
            np.stack([s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)], -1),
        ],
        -2,
    )


def mat_to_quat(R) -> np.ndarray:
    """Canonical unit quaternion (w >= 0) of a rotation matrix.  (..., 3, 3) -> (..., 4)."""
    R = _f64(R)
    r00, r11, r22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    r01, r02, r10, r12, r20, r21 = R[..., 0, 1], R[..., 0, 2], R[..., 1, 0], R[..., 1, 2], R[..., 2, 0], R[..., 2, 1]
    # Shepperd's method: of the four algebraically equivalent solutions, use the one that divides
    # by the largest component, so it never divides by ~0.
    four_sq = np.stack(
        [1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22, 1 + r00 + r11 + r22], -1
    )  # (4 q_i^2) for i = x, y, z, w
    big = 0.5 * np.sqrt(np.maximum(four_sq, 0.0))
    candidates = np.stack(
        [
            np.stack([4 * big[..., 0] ** 2, r01 + r10, r02 + r20, r21 - r12], -1),
            np.stack([r01 + r10, 4 * big[..., 1] ** 2, r12 + r21, r02 - r20], -1),
            np.stack([r02 + r20, r12 + r21, 4 * big[..., 2] ** 2, r10 - r01], -1),
            np.stack([r21 - r12, r02 - r20, r10 - r01, 4 * big[..., 3] ** 2], -1),
        ],
        -2,
    ) / (4 * np.maximum(big, 0.1)[..., None])
    idx = np.argmax(big, axis=-1)
    q = np.take_along_axis(candidates, idx[..., None, None], axis=-2)[..., 0, :]
    q = quat_normalize(q)
    return np.where(q[..., 3:] < 0, -q, q)


def quat_slerp(q0, q1, t) -> np.ndarray:
    """Shortest-path spherical interpolation; t scalar or broadcastable to (...,).  -> (..., 4)."""
    q0, q1 = quat_normalize(q0), quat_normalize(q1)
    t = _f64(t)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)  # q and -q are the same rotation: take the short arc
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6  # nearly identical: slerp -> lerp
    safe = np.where(near, 1.0, sin_theta)
    s0 = np.where(near, 1 - t, np.sin((1 - t) * theta) / safe)
    s1 = np.where(near, t, np.sin(t * theta) / safe)
    return quat_normalize(s0 * q0 + s1 * q1)


def validate_quat(q, name: str = "quaternion", tol: float = 1e-2) -> np.ndarray:
    """Check q is a finite (..., 4) quaternion with ||q| - 1| <= tol; return it normalised.

    Slightly non-unit quaternions (within tol, e.g. float32 round-off or values read from a
    config) are normalised rather than rejected. Raises ValueError naming `name`, the offending
    value and what was expected.  (..., 4) -> (..., 4).
    """
    try:
        arr = _f64(q)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be a numeric array of shape (..., 4) (x, y, z, w); got {q!r}") from e
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(f"{name} must have shape (..., 4) (x, y, z, w); got shape {arr.shape}: {q!r}")
    finite = np.all(np.isfinite(arr), axis=-1)
    if not np.all(finite):
        raise ValueError(f"{name} must be finite; got {arr[~finite]!r}")
    norm = np.linalg.norm(arr, axis=-1)
    bad = np.abs(norm - 1.0) > tol
    if np.any(bad):
        raise ValueError(
            f"{name} must be a unit quaternion (x, y, z, w) with |norm - 1| <= {tol}; "
            f"got {arr[bad]!r} with norm {norm[bad]!r}"
        )
    return arr / norm[..., None]


# --------------------------------------------------------------------------- yaw (rotations about world z)


def wrap_half_turn(angle) -> np.ndarray:
    """The angle of a half-turn-symmetric object (a rectangular pin, a box) in [-pi/2, pi/2).  (...,) -> (...,)."""
    return (_f64(angle) + np.pi / 2.0) % np.pi - np.pi / 2.0


def yaw_to_quat(yaw) -> np.ndarray:
    """Rotation by `yaw` about world +z, xyzw.  (...,) -> (..., 4)."""
    half = _f64(yaw) / 2.0
    zero = np.zeros_like(half)
    return np.stack([zero, zero, np.sin(half), np.cos(half)], -1)


def tcp_down_quat(yaw) -> np.ndarray:
    """The TCP pointing straight down (the home orientation Rx(pi)) turned by `yaw` about world z:
    Rz(yaw) Rx(pi), xyzw.  (...,) -> (..., 4)."""
    half = _f64(yaw) / 2.0
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), np.sin(half), zero, zero], -1)


def quat_xyzw_to_wxyz(q) -> np.ndarray:
    """(x, y, z, w) -> (w, x, y, z), MuJoCo's order (model.body_quat, free-joint qpos).  (..., 4) -> (..., 4)."""
    return _f64(q)[..., [3, 0, 1, 2]]


# --------------------------------------------------------------------------- SO(3)


def so3_exp(omega) -> np.ndarray:
    """Axis-angle vector -> rotation matrix (Rodrigues), stable near 0.  (..., 3) -> (..., 3, 3)."""
    omega = _f64(omega)
    A, B, _ = _so3_coeffs(np.linalg.norm(omega, axis=-1))
    K = _skew(omega)
    return np.eye(3) + A[..., None, None] * K + B[..., None, None] * (K @ K)


def so3_log(R) -> np.ndarray:
    """Rotation matrix -> axis-angle vector with angle in [0, pi], stable near 0 and pi.  (..., 3, 3) -> (..., 3)."""
    R = _f64(R)
    axis_sin = 0.5 * _vee(R - np.swapaxes(R, -1, -2))  # = sin(theta) * axis
    cos_t = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    sin_t = np.linalg.norm(axis_sin, axis=-1)
    theta = np.arctan2(sin_t, cos_t)  # accurate over the whole range, unlike arccos near 0 and pi
    small = theta < _SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    safe_sin = np.where(small | (sin_t == 0.0), 1.0, sin_t)  # sin_t == 0 at exactly pi: handled below
    scale = np.where(small, 1 + theta**2 / 6 + 7 * theta**4 / 360, t / safe_sin)
    omega = scale[..., None] * axis_sin
    # Near pi, sin(theta) -> 0 and axis_sin carries no direction; recover the axis from the
    # symmetric part instead: (R + R^T)/2 = I + (1 - cos) (n n^T - I).
    near_pi = cos_t < -0.9
    if np.any(near_pi):
        S = 0.5 * (R + np.swapaxes(R, -1, -2))
        one_minus_cos = np.where(near_pi, 1 - cos_t, 1.0)  # the other entries are discarded below
        nnT = (S - np.eye(3)) / one_minus_cos[..., None, None] + np.eye(3)
        i = np.argmax(np.diagonal(nnT, axis1=-2, axis2=-1), axis=-1)
        n = np.take_along_axis(nnT, i[..., None, None], axis=-1)[..., 0]  # column i = n * n_i
        n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)
        n = np.where(np.sum(n * axis_sin, axis=-1, keepdims=True) < 0, -n, n)
        omega = np.where(near_pi[..., None], theta[..., None] * n, omega)
    return omega


def quat_to_axis_angle(q) -> np.ndarray:
    """Unit quaternion -> axis-angle vector with angle in [0, pi].  (..., 4) -> (..., 3)."""
    q = quat_normalize(q)
    q = np.where(q[..., 3:] < 0, -q, q)
    xyz, w = q[..., :3], q[..., 3]
    s = np.linalg.norm(xyz, axis=-1)
    small = s < 1e-6  # then w ~ 1 and 2 atan2(s, w) / s ~ (2 / w) (1 - s^2 / (3 w^2))
    ws, ss = np.where(small, w, 1.0), np.where(small, 1.0, s)  # safe denominators for each branch
    scale = np.where(small, 2 / ws * (1 - s**2 / (3 * ws**2)), 2 * np.arctan2(s, w) / ss)
    return scale[..., None] * xyz


def axis_angle_to_quat(omega) -> np.ndarray:
    """Axis-angle vector -> unit quaternion.  (..., 3) -> (..., 4)."""
    omega = _f64(omega)
    theta = np.linalg.norm(omega, axis=-1)
    small = theta < _SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    s = np.where(small, 0.5 - theta**2 / 48 + theta**4 / 3840, np.sin(t / 2) / t)  # sin(theta/2)/theta
    return np.concatenate([s[..., None] * omega, np.cos(theta / 2)[..., None]], -1)


# --------------------------------------------------------------------------- 6D rotation


def mat_to_rot6d(R) -> np.ndarray:
    """First two columns of R: [R00, R10, R20, R01, R11, R21].  (..., 3, 3) -> (..., 6)."""
    R = _f64(R)
    return np.concatenate([R[..., :, 0], R[..., :, 1]], -1)


def rot6d_to_mat(d6) -> np.ndarray:
    """Gram-Schmidt of the two 3-vectors into columns b1, b2, b1 x b2.  (..., 6) -> (..., 3, 3)."""
    d6 = _f64(d6)
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = a1 / np.linalg.norm(a1, axis=-1, keepdims=True)
    b2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = b2 / np.linalg.norm(b2, axis=-1, keepdims=True)
    return np.stack([b1, b2, np.cross(b1, b2)], -1)


def quat_to_rot6d(q) -> np.ndarray:
    """(..., 4) -> (..., 6)."""
    return mat_to_rot6d(quat_to_mat(q))


def rot6d_to_quat(d6) -> np.ndarray:
    """Canonical quaternion (w >= 0).  (..., 6) -> (..., 4)."""
    return mat_to_quat(rot6d_to_mat(d6))


# --------------------------------------------------------------------------- SE(3)


def pose_to_mat(pos, quat) -> np.ndarray:
    """(..., 3), (..., 4) -> (..., 4, 4) homogeneous matrix."""
    pos, R = _f64(pos), quat_to_mat(quat)
    batch = np.broadcast_shapes(pos.shape[:-1], R.shape[:-2])
    T = np.zeros(batch + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = pos
    T[..., 3, 3] = 1.0
    return T


def mat_to_pose(T) -> tuple[np.ndarray, np.ndarray]:
    """(..., 4, 4) -> (pos (..., 3), canonical quat (..., 4))."""
    T = _f64(T)
    return T[..., :3, 3].copy(), mat_to_quat(T[..., :3, :3])


def se3_compose(T1, T2) -> np.ndarray:
    """T1 @ T2.  (..., 4, 4), (..., 4, 4) -> (..., 4, 4)."""
    return _f64(T1) @ _f64(T2)


def se3_inverse(T) -> np.ndarray:
    """Closed-form inverse [[R^T, -R^T p], [0, 1]].  (..., 4, 4) -> (..., 4, 4)."""
    T = _f64(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ T[..., :3, 3:])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def pose_compose(p1, q1, p2, q2) -> tuple[np.ndarray, np.ndarray]:
    """Pose of T1 @ T2 as (p1 + R1 p2, q1 * q2).  (..., 3), (..., 4), (..., 3), (..., 4) -> ((..., 3), (..., 4))."""
    p = _f64(p1) + (quat_to_mat(q1) @ _f64(p2)[..., None])[..., 0]
    return p, quat_normalize(quat_multiply(q1, q2))


def pose_inverse(p, q) -> tuple[np.ndarray, np.ndarray]:
    """Inverse pose (-R^T p, conj(q)).  (..., 3), (..., 4) -> ((..., 3), (..., 4))."""
    qi = quat_conjugate(quat_normalize(q))
    return -(quat_to_mat(qi) @ _f64(p)[..., None])[..., 0], qi


def se3_exp(xi) -> np.ndarray:
    """True SE(3) exponential: R = so3_exp(w), p = V(w) v with the left Jacobian V.  (..., 6) -> (..., 4, 4)."""
    xi = _f64(xi)
    v, w = xi[..., :3], xi[..., 3:]
    A, B, C = _so3_coeffs(np.linalg.norm(w, axis=-1))
    K = _skew(w)
    K2 = K @ K
    eye = np.eye(3)
    R = eye + A[..., None, None] * K + B[..., None, None] * K2
    V = eye + B[..., None, None] * K + C[..., None, None] * K2
    T = np.zeros(xi.shape[:-1] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = (V @ v[..., None])[..., 0]
    T[..., 3, 3] = 1.0
    return T


def se3_log(T) -> np.ndarray:
    """Inverse of se3_exp (rotation angle in [0, pi]): xi = (V^-1 p, so3_log(R)).  (..., 4, 4) -> (..., 6)."""
    T = _f64(T)
    w = so3_log(T[..., :3, :3])
    theta = np.linalg.norm(w, axis=-1)
    small = theta < _SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    # V^-1 = I - K/2 + D K^2 with D = (1 - (t/2) cot(t/2)) / t^2
    D = np.where(small, 1 / 12 + theta**2 / 720 + theta**4 / 30240, (1 - (t / 2) / np.tan(t / 2)) / t**2)
    K = _skew(w)
    V_inv = np.eye(3) - 0.5 * K + D[..., None, None] * (K @ K)
    v = (V_inv @ T[..., :3, 3:])[..., 0]
    return np.concatenate([v, w], -1)


def twist_to_pose_increment(xi) -> np.ndarray:
    """Decoupled increment: translation = v, rotation = so3_exp(w).  (..., 6) -> (..., 4, 4).

    Used for per-step residual corrections instead of se3_exp because each channel of the
    corrector's residual then moves exactly one interpretable axis of the TCP frame (right-multiply,
    T_tcp @ increment, for a TCP-frame correction): a pure yaw never translates the TCP, a pure x
    never rotates it. It differs from se3_exp(xi) only in the translation, by V(w) v - v =
    w x v / 2 + O(|xi|^3), i.e. the two agree up to an O(|xi|^2) error for small twists.
    """
    xi = _f64(xi)
    T = np.zeros(xi.shape[:-1] + (4, 4))
    T[..., :3, :3] = so3_exp(xi[..., 3:])
    T[..., :3, 3] = xi[..., :3]
    T[..., 3, 3] = 1.0
    return T


def pose_error(p_target, q_target, p_current, q_current) -> np.ndarray:
    """World-frame error (p_target - p_current, so3_log(R_target R_current^T)) for the impedance controller.

    (..., 3), (..., 4), (..., 3), (..., 4) -> (..., 6).
    """
    dp = _f64(p_target) - _f64(p_current)
    R_err = quat_to_mat(q_target) @ np.swapaxes(quat_to_mat(q_current), -1, -2)
    dw = so3_log(R_err)
    dp, dw = np.broadcast_arrays(dp, dw)
    return np.concatenate([dp, dw], -1)


# --------------------------------------------------------------------------- policy actions


def action8_to_action10(a) -> np.ndarray:
    """Env action (pos 3, quat xyzw 4, width 1) -> diffusion action (pos 3, rot6d 6, width 1).  (..., 8) -> (..., 10)."""
    a = _f64(a)
    return np.concatenate([a[..., :3], quat_to_rot6d(a[..., 3:7]), a[..., 7:8]], -1)


def action10_to_action8(a) -> np.ndarray:
    """Diffusion action (pos 3, rot6d 6, width 1) -> env action with canonical quat (w >= 0).  (..., 10) -> (..., 8)."""
    a = _f64(a)
    return np.concatenate([a[..., :3], rot6d_to_quat(a[..., 3:9]), a[..., 9:10]], -1)


def _reference(actions, ref_pose):
    """(actions, the reference's position and unit quaternion with an axis for the chunk's steps where `actions`
    has one more leading axis than `ref_pose`)."""
    a, ref = _f64(actions), _f64(ref_pose)
    p, q = ref[..., :3], quat_normalize(ref[..., 3:7])
    if a.ndim > ref.ndim:
        p, q = p[..., None, :], q[..., None, :]
    return a, p, q


def actions_in_frame(actions, ref_pose) -> np.ndarray:
    """Actions (pos 3, quat xyzw 4, width 1) expressed in the frame of the pose `ref_pose` (pos 3, quat 4): each pose
    becomes T_ref^-1 T_a (UMI's and RDP's relative action frame, the latest observed TCP pose as the reference); the
    width, not a pose, stays as it is.  (..., 8), (..., 7) -> (..., 8); one reference may serve a chunk (..., H, 8)."""
    a, p_ref, q_ref = _reference(actions, ref_pose)
    p, q = pose_compose(*pose_inverse(p_ref, q_ref), a[..., :3], a[..., 3:7])
    return np.concatenate([p, q, a[..., 7:]], -1)


def actions_from_frame(actions, ref_pose) -> np.ndarray:
    """The inverse of actions_in_frame: relative actions mapped back to the world with T_ref T_rel (the reference
    being the TCP pose of the instant the plan's observation was taken).  (..., 8), (..., 7) -> (..., 8)."""
    a, p_ref, q_ref = _reference(actions, ref_pose)
    p, q = pose_compose(p_ref, q_ref, a[..., :3], a[..., 3:7])
    return np.concatenate([p, q, a[..., 7:]], -1)
