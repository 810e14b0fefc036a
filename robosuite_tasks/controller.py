"""Cartesian impedance control of the TCP pose, evaluated at every physics substep.

The arm is commanded at f_c (24 Hz) with an absolute TCP target; within each control period the
target is interpolated (linear in position, slerp in orientation) across the physics substeps, the
way the paper streams interpolated targets to its >500 Hz low-level controller. The control law is

    tau = J^T (K e - D v) + N^T (k_null (q_home - q) - d_null qdot) + bias(q, qdot)

with e the 6-D pose error, v the TCP twist, K = R diag(stiffness) R^T the stiffness stated in the
TCP frame, and bias the gravity + Coriolis torques of the arm and gripper. We do not use
robosuite's OSC: OSC scales its gains by the operational-space inertia, so its contact stiffness
changes with the arm's configuration, while contact-rich tasks (and the paper's force targets)
need a stated stiffness: pressing the target d metres into a rigid surface yields K_z * d newtons.
The damping is critical per TCP axis, D_i = 2 zeta sqrt(K_i Lambda_ii) with Lambda = pinv(J M^-1 J^T)
the operational-space inertia (in the TCP frame), and N^T = I - J^T pinv(J)^T the null-space projector;
both are refreshed once per control period.

Speed: the law runs 480 times per simulated second, so its per-substep and per-period parts
are numba-compiled functions (`_impedance_law`, `_interpolated_commands`, ...) on views into MjData.
They compile once, on first use, into __pycache__, and load from there after.
"""

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numba import njit


# Translational N/m (x y z) then rotational N*m/rad (roll pitch yaw), in the TCP frame.
DEFAULT_STIFFNESS = (1000.0, 1000.0, 1000.0, 60.0, 60.0, 60.0)


@dataclass
class ImpedanceGains:
    """Gains of the Cartesian impedance law; `stiffness` is the documented knob of every task."""

    stiffness: tuple = DEFAULT_STIFFNESS  # K, TCP frame: [N/m]*3 + [N*m/rad]*3
    damping_ratio: float = 1.0  # zeta: D_i = 2 zeta sqrt(K_i Lambda_ii)
    nullspace_stiffness: float = 10.0  # N*m/rad, pulls the elbow toward the home posture
    nullspace_damping: float = 2.0  # N*m*s/rad
    stiffness_array: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        k = np.asarray(self.stiffness, dtype=np.float64)
        if k.shape != (6,) or not np.all(np.isfinite(k)) or np.any(k < 0):
            raise ValueError(
                f"stiffness={self.stiffness!r}: expected 6 finite non-negative values "
                "(x y z in N/m, roll pitch yaw in N*m/rad, TCP frame)"
            )
        if not (0.0 < self.damping_ratio <= 5.0):
            raise ValueError(f"damping_ratio={self.damping_ratio!r}: expected a value in (0, 5]")
        self.stiffness_array = k


@njit(cache=True)
def _impedance_law(p, r, p_cmd, rot_err, jacp, jacr, dof, q, qdot, bias, qpos_adr, k, d, null_proj, k_null, d_null,
                   q_home, out):
    """The impedance law of the module docstring, compiled: `out` (7,) = the arm torques.

    p (3,), r (9,, row-major): TCP position and rotation; p_cmd: commanded position; rot_err: the TCP-frame
    rotation error (mju_subQuat); jacp, jacr (3, nv): the TCP's world Jacobian; dof, qpos_adr: the arm's
    qvel and qpos addresses; q, qdot, bias: MjData's qpos, qvel, qfrc_bias; k, d (6,): stiffness and damping
    in the TCP frame; null_proj (7, 7): N^T; k_null, d_null: null-space gains; q_home (7,).
    """
    n = dof.shape[0]
    e = np.empty(6)  # pose error, TCP frame: R^T (p_cmd - p), rotation error
    v = np.zeros(6)  # TCP twist, TCP frame: R^T J qdot
    for a in range(3):
        e[a] = r[a] * (p_cmd[0] - p[0]) + r[3 + a] * (p_cmd[1] - p[1]) + r[6 + a] * (p_cmd[2] - p[2])
        e[3 + a] = rot_err[a]
    for j in range(n):
        qd = qdot[dof[j]]
        for a in range(3):
            jp = r[a] * jacp[0, dof[j]] + r[3 + a] * jacp[1, dof[j]] + r[6 + a] * jacp[2, dof[j]]
            jr = r[a] * jacr[0, dof[j]] + r[3 + a] * jacr[1, dof[j]] + r[6 + a] * jacr[2, dof[j]]
            v[a] += jp * qd
            v[3 + a] += jr * qd
    w = np.empty(6)  # TCP-frame wrench K e - D v, rotated to the world frame below
    for a in range(6):
        w[a] = k[a] * e[a] - d[a] * v[a]
    w_world = np.empty(6)
    for a in range(3):
        w_world[a] = r[3 * a] * w[0] + r[3 * a + 1] * w[1] + r[3 * a + 2] * w[2]
        w_world[3 + a] = r[3 * a] * w[3] + r[3 * a + 1] * w[4] + r[3 * a + 2] * w[5]
    tau_null = np.empty(n)
    for j in range(n):
        tau_null[j] = k_null * (q_home[j] - q[qpos_adr[j]]) - d_null * qdot[dof[j]]
    for j in range(n):
        t = bias[dof[j]]
        for a in range(3):
            t += jacp[a, dof[j]] * w_world[a] + jacr[a, dof[j]] * w_world[3 + a]
        for i in range(n):
            t += null_proj[j, i] * tau_null[i]
        out[j] = t
    return out


@njit(cache=True)
def _interpolated_commands(p0, q0, p1, q1, n, pos_cmds, quat_cmds):
    """The commands of the n substeps of a control period, t = 1/n .. 1 (compiled): pos_cmds (n, 3) linear
    from p0 to p1, quat_cmds (n, 4) the shortest-path slerp from q0 to q1 (xyzw in, wxyz out for
    mju_subQuat). The formulas of phaforce_bench.lib.geometry.quat_slerp."""
    q0 = q0 / np.sqrt(np.sum(q0 * q0))
    q1 = q1 / np.sqrt(np.sum(q1 * q1))
    dot = np.sum(q0 * q1)
    if dot < 0:  # q and -q are the same rotation: take the short arc
        q1 = -q1
    theta = np.arccos(min(max(abs(dot), -1.0), 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6  # nearly identical: slerp -> lerp
    for i in range(n):
        t = (i + 1) / n
        pos_cmds[i] = p0 + t * (p1 - p0)
        s0 = 1 - t if near else np.sin((1 - t) * theta) / sin_theta
        s1 = t if near else np.sin(t * theta) / sin_theta
        q = s0 * q0 + s1 * q1
        q = q / np.sqrt(np.sum(q * q))
        quat_cmds[i, 0] = q[3]
        quat_cmds[i, 1:] = q[:3]


def _pinv(a, rcond):
    """np.linalg.pinv(a, rcond) for one real matrix, step for step (the same values), without its
    broadcasting and checks. (numpy, not numba: numba's LAPACK bindings take ~20 s to compile.)"""
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    large = s > rcond * s.max()
    s = np.divide(1, s, where=large, out=s)
    s[~large] = 0
    return np.matmul(vt.T, s[:, None] * u.T)


@njit(cache=True)
def _arm_blocks(mass, dof, jacp, jacr):
    """The arm's block of the joint-space inertia (7, 7) and its TCP Jacobian (6, 7), from MuJoCo's full
    (nv, nv) inertia and (3, nv) Jacobians (compiled: no fancy-index copies)."""
    n = dof.shape[0]
    m_arm = np.empty((n, n))
    jac = np.empty((6, n))
    for j in range(n):
        for i in range(n):
            m_arm[i, j] = mass[dof[i], dof[j]]
        for a in range(3):
            jac[a, j] = jacp[a, dof[j]]
            jac[3 + a, j] = jacr[a, dof[j]]
    return m_arm, jac


@njit(cache=True)
def _critical_damping(lam, r, k, zeta):
    """D (6,) = 2 zeta sqrt(K Lambda_tcp): Lambda_tcp the diagonal of R6^T Lambda R6 (R6 = diag(R, R), r (9,)
    row-major), floored at 1e-3 (compiled)."""
    damping = np.empty(6)
    for blk in range(2):
        for a in range(3):
            v = 0.0
            for i in range(3):
                for j in range(3):
                    v += r[3 * i + a] * lam[3 * blk + i, 3 * blk + j] * r[3 * j + a]
            damping[3 * blk + a] = 2.0 * zeta * np.sqrt(k[3 * blk + a] * max(v, 1e-3))
    return damping


class CartesianImpedanceController:
    """Tracks an absolute TCP pose target with a compliant Cartesian impedance law.

    The law runs at every physics substep: `compute_torques` makes three MuJoCo calls (the TCP
    quaternion, its error, the Jacobian, into preallocated buffers) and one compiled function
    (`_impedance_law`) on views into MjData, with no Python loop and no allocation; the damping and
    the null-space projector are refreshed once per control period (`set_target`).

    Args:
        model, data: the MuJoCo model and data (robosuite's ``sim.model._model`` / ``sim.data._data``).
        tcp_site: id of the TCP site whose pose is controlled.
        qpos_idx, qvel_idx, actuator_idx: addresses of the arm's 7 joints and torque motors.
        q_home: null-space posture (7,).
        gains: ImpedanceGains.
    """

    def __init__(self, model, data, tcp_site, qpos_idx, qvel_idx, actuator_idx, q_home, gains):
        self.model, self.data = model, data
        self.tcp_site = tcp_site
        self.qpos_idx = np.asarray(qpos_idx, dtype=np.int64)
        self.qvel_idx = np.asarray(qvel_idx, dtype=np.int64)
        self.actuator_idx = np.asarray(actuator_idx)
        self.q_home = np.asarray(q_home, dtype=np.float64)
        self.gains = gains
        # Views into MjData, valid for its lifetime (MuJoCo never reallocates its arrays).
        self._xpos = data.site_xpos[tcp_site]
        self._xmat = data.site_xmat[tcp_site]  # (9,) row-major
        self._qpos, self._qvel, self._bias = data.qpos, data.qvel, data.qfrc_bias
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._mass = np.zeros((model.nv, model.nv))
        self._quat_buf = np.zeros(4)
        self._rot_err = np.zeros(3)
        self._tau = np.zeros(len(self.qvel_idx))
        self._eye = np.eye(len(self.qvel_idx))
        self._goal = None  # set by reset(), once the simulation state is computed
        self._pos_cmds, self._quat_cmds = np.empty((0, 3)), np.empty((0, 4))  # a period's commands (set_target)

    def reset(self):
        """Hold the current TCP pose (call after the simulation state was reset)."""
        pos, quat = self.tcp_pose()
        self._goal = (pos, quat)
        self.set_target(pos, quat, 1)

    def tcp_pose(self):
        """Current TCP position (3,) and quaternion xyzw (4,) in the world frame."""
        pos = self._xpos.copy()
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self._xmat)  # wxyz
        return pos, quat[[1, 2, 3, 0]]

    @property
    def target(self):
        """The goal of the current control period: position (3,), quaternion xyzw (4,)."""
        return self._goal

    def set_target(self, pos, quat, n_substeps):
        """Start a control period of `n_substeps` that moves the commanded pose from the last goal to this one.

        The interpolated commands (linear position, slerp orientation) are computed here once, and the
        damping and null-space projector are refreshed at the current configuration.
        """
        (p0, q0), p1, q1 = self._goal, np.asarray(pos, dtype=np.float64), np.asarray(quat, dtype=np.float64)
        if self._pos_cmds.shape[0] != n_substeps:  # reused from period to period (every step has the same count)
            self._pos_cmds, self._quat_cmds = np.empty((n_substeps, 3)), np.empty((n_substeps, 4))  # wxyz
        _interpolated_commands(p0, q0, p1, q1, n_substeps, self._pos_cmds, self._quat_cmds)
        self._goal = (p1, q1)
        self._refresh_dynamics()

    def _refresh_dynamics(self):
        # Once per control period: critical damping per TCP axis from the operational-space
        # inertia, and the null-space projector of the posture task.
        mujoco.mj_fullM(self.model, self._mass, self.data.qM)
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.tcp_site)
        m_arm, jac = _arm_blocks(self._mass, self.qvel_idx, self._jacp, self._jacr)
        lam = _pinv(jac @ np.linalg.solve(m_arm, jac.T), 1e-4)  # operational-space inertia
        self._damping = _critical_damping(lam, self._xmat, self.gains.stiffness_array, float(self.gains.damping_ratio))
        self._null_proj = self._eye - jac.T @ _pinv(jac, 1e-4).T

    def compute_torques(self, i):
        """Arm torques (7,) tracking the interpolated command of substep `i` of the control period."""
        mujoco.mju_mat2Quat(self._quat_buf, self._xmat)
        mujoco.mju_subQuat(self._rot_err, self._quat_cmds[i], self._quat_buf)  # current * exp(err) = command
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.tcp_site)
        g = self.gains
        return _impedance_law(self._xpos, self._xmat, self._pos_cmds[i], self._rot_err, self._jacp, self._jacr,
                              self.qvel_idx, self._qpos, self._qvel, self._bias, self.qpos_idx, g.stiffness_array,
                              self._damping, self._null_proj, g.nullspace_stiffness, g.nullspace_damping,
                              self.q_home, self._tau)

    def apply(self, i):
        """Write the arm torques of substep `i` into data.ctrl (MuJoCo clips them to the torque limits)."""
        self.data.ctrl[self.actuator_idx] = self.compute_torques(i)
