"""The flange F/T sensor as a policy sees it: the external wrench at the TCP, in the TCP frame.

MuJoCo's force/torque sensors at the `ft_frame` site (the flange) report the wrench the arm
transmits into the gripper subtree, in the site frame, including the weight of gripper and held
tool. We remove that weight (and a declared payload's), move the moment to the TCP and express
it in the TCP frame, so that at rest in free space the reading is ~0 and pressing the tool onto a
surface reads F_z = -F_n (the paper's convention: the environment pushes back along -z_TCP).

Readings are averaged over the physics substeps of each control period (an anti-aliasing filter
at f_c) and kept in a ring buffer holding the last H_w samples (`wrench_hist`, oldest first).
"""

import numpy as np

from phaforce_bench.lib.constants import WRENCH_WINDOW

H_W = WRENCH_WINDOW  # H_w: wrench-history window length in control steps (~1.5 s at 24 Hz)
GRAVITY = np.array([0.0, 0.0, -9.81])


def _cross(a, b):
    # np.cross costs ~10 us per call (axis handling); this runs at every physics substep.
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))


class FlangeWrenchSensor:
    """Gravity-compensated, TCP-frame wrench, sampled at the control rate into a ring buffer.

    Args:
        model, data: MuJoCo model/data.
        force_adr, torque_adr: sensordata addresses of the flange force and torque sensors.
        ft_site, tcp_site: site ids of the sensor frame and the TCP.
        gripper_body: id of the body carrying `ft_frame` (the root of the subtree below the sensor).
        history: ring-buffer length (H_w).
        noise_std: (force N, torque N*m) std of white sensor noise added to each control-rate sample.
        rng: numpy Generator for the noise.
    """

    def __init__(self, model, data, force_adr, torque_adr, ft_site, tcp_site, gripper_body,
                 history=H_W, noise_std=(0.0, 0.0), rng=None):
        self.model, self.data = model, data
        self.force_adr, self.torque_adr = force_adr, torque_adr
        self.ft_site, self.tcp_site, self.gripper_body = ft_site, tcp_site, gripper_body
        self.history = history
        self.noise_std = np.repeat(np.asarray(noise_std, dtype=np.float64), 3)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.payload_mass = 0.0
        self.payload_com_tcp = np.zeros(3)
        self._buffer = np.zeros((history, 6))
        self._head = 0  # index of the oldest sample
        self._sum = np.zeros(6)
        self._count = 0
        self.last = np.zeros(6)

    def set_payload(self, mass, com_tcp=(0.0, 0.0, 0.0)):
        """Declare a held tool (kg, centre of mass in the TCP frame) whose weight is compensated too."""
        if not np.isfinite(mass) or mass < 0:
            raise ValueError(f"payload mass={mass!r}: expected a finite value >= 0 kg")
        self.payload_mass = float(mass)
        self.payload_com_tcp = np.asarray(com_tcp, dtype=np.float64)

    def instantaneous(self):
        """External wrench (6,) = (F, tau) at the TCP in the TCP frame, from the current sensordata."""
        d = self.data
        r_site = d.site_xmat[self.ft_site].reshape(3, 3)
        p_site = d.site_xpos[self.ft_site]
        r_tcp = d.site_xmat[self.tcp_site].reshape(3, 3)
        p_tcp = d.site_xpos[self.tcp_site]
        # The sensor reads the parent's (arm's) wrench on the subtree; static balance gives the
        # environment's wrench on it: F_ext = -F_sensor - m g, tau_ext = -tau_sensor - r_com x m g.
        f_world = -(r_site @ d.sensordata[self.force_adr:self.force_adr + 3])
        t_world = -(r_site @ d.sensordata[self.torque_adr:self.torque_adr + 3])
        m_sub = self.model.body_subtreemass[self.gripper_body]
        com = d.subtree_com[self.gripper_body]
        f_world -= m_sub * GRAVITY
        t_world -= _cross(com - p_site, m_sub * GRAVITY)
        if self.payload_mass > 0.0:
            com_p = p_tcp + r_tcp @ self.payload_com_tcp
            f_world -= self.payload_mass * GRAVITY
            t_world -= _cross(com_p - p_site, self.payload_mass * GRAVITY)
        t_tcp_world = t_world + _cross(p_site - p_tcp, f_world)  # moment about the TCP
        out = np.empty(6)
        out[:3] = r_tcp.T @ f_world
        out[3:] = r_tcp.T @ t_tcp_world
        return out

    def reset(self):
        """Fill the history with the current reading (like padding by repetition at episode start)."""
        self._sum[:] = 0.0
        self._count = 0
        self.last = self.instantaneous()
        self._buffer[:] = self.last
        self._head = 0

    def accumulate(self):
        """Add this physics substep's reading to the running control-period average."""
        self._sum += self.instantaneous()
        self._count += 1

    def sample(self):
        """Close the control period: average, add noise, push into the ring buffer; returns (6,)."""
        mean = self._sum / max(self._count, 1)
        if self.noise_std.any():
            mean = mean + self.rng.normal(0.0, self.noise_std)
        self._sum[:] = 0.0
        self._count = 0
        self._buffer[self._head] = mean
        self._head = (self._head + 1) % self.history
        self.last = mean
        return mean

    @property
    def wrench_hist(self):
        """The last H_w control-rate samples, oldest first: (H_w, 6)."""
        return np.concatenate((self._buffer[self._head:], self._buffer[:self._head]))
