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
"""

from dataclasses import dataclass, field

import mujoco
import numpy as np

from phaforce_bench.lib.geometry import quat_slerp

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


class CartesianImpedanceController:
    """Tracks an absolute TCP pose target with a compliant Cartesian impedance law.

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
        self.qpos_idx = np.asarray(qpos_idx)
        self.qvel_idx = np.asarray(qvel_idx)
        self.actuator_idx = np.asarray(actuator_idx)
        self.q_home = np.asarray(q_home, dtype=np.float64)
        self.gains = gains
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._mass = np.zeros((model.nv, model.nv))
        self._jac = np.zeros((6, len(self.qvel_idx)))
        self._quat_buf = np.zeros(4)
        self._rot_err = np.zeros(3)
        self._e_tcp = np.zeros(6)
        self._goal = None  # set by reset(), once the simulation state is computed

    def reset(self):
        """Hold the current TCP pose (call after the simulation state was reset)."""
        pos, quat = self.tcp_pose()
        self._goal = (pos, quat)
        self.set_target(pos, quat, 1)

    def tcp_pose(self):
        """Current TCP position (3,) and quaternion xyzw (4,) in the world frame."""
        pos = self.data.site_xpos[self.tcp_site].copy()
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self.tcp_site])  # wxyz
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
        frac = (np.arange(1, n_substeps + 1) / n_substeps)[:, None]
        self._pos_cmds = p0 + frac * (p1 - p0)  # (n, 3)
        self._quat_cmds = quat_slerp(q0, q1, frac[:, 0])[:, [3, 0, 1, 2]]  # (n, 4) wxyz for mju_subQuat
        self._goal = (p1, q1)
        self._refresh_dynamics()

    def _jacobian(self):
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.tcp_site)
        self._jac[:3] = self._jacp[:, self.qvel_idx]
        self._jac[3:] = self._jacr[:, self.qvel_idx]
        return self._jac  # (6, 7), world frame

    def _refresh_dynamics(self):
        # Once per control period: critical damping per TCP axis from the operational-space
        # inertia, and the null-space projector of the posture task.
        mujoco.mj_fullM(self.model, self._mass, self.data.qM)
        m_arm = self._mass[np.ix_(self.qvel_idx, self.qvel_idx)]
        jac = self._jacobian()
        lam = np.linalg.pinv(jac @ np.linalg.solve(m_arm, jac.T), rcond=1e-4)
        rot = self.data.site_xmat[self.tcp_site].reshape(3, 3)
        r6 = np.zeros((6, 6))
        r6[:3, :3] = rot
        r6[3:, 3:] = rot
        lam_tcp = np.clip(np.diag(r6.T @ lam @ r6), 1e-3, None)
        self._damping = 2.0 * self.gains.damping_ratio * np.sqrt(self.gains.stiffness_array * lam_tcp)
        self._null_proj = np.eye(len(self.qvel_idx)) - jac.T @ np.linalg.pinv(jac, rcond=1e-4).T

    def compute_torques(self, i):
        """Arm torques (7,) tracking the interpolated command of substep `i` of the control period."""
        d = self.data
        rot = d.site_xmat[self.tcp_site].reshape(3, 3)
        quat = self._quat_buf
        mujoco.mju_mat2Quat(quat, d.site_xmat[self.tcp_site])
        # Pose error in the TCP frame: K and D are diagonal there.
        e_tcp = self._e_tcp
        e_tcp[:3] = rot.T @ (self._pos_cmds[i] - d.site_xpos[self.tcp_site])
        mujoco.mju_subQuat(self._rot_err, self._quat_cmds[i], quat)  # current * exp(err) = command
        e_tcp[3:] = self._rot_err
        jac = self._jacobian()
        qvel = d.qvel[self.qvel_idx]
        twist = jac @ qvel
        v_tcp = np.concatenate((rot.T @ twist[:3], rot.T @ twist[3:]))
        w_tcp = self.gains.stiffness_array * e_tcp - self._damping * v_tcp
        wrench = np.concatenate((rot @ w_tcp[:3], rot @ w_tcp[3:]))
        q = d.qpos[self.qpos_idx]
        tau_null = self.gains.nullspace_stiffness * (self.q_home - q) - self.gains.nullspace_damping * qvel
        return jac.T @ wrench + self._null_proj @ tau_null + d.qfrc_bias[self.qvel_idx]

    def apply(self, i):
        """Write the arm torques of substep `i` into data.ctrl (MuJoCo clips them to the torque limits)."""
        self.data.ctrl[self.actuator_idx] = self.compute_torques(i)
