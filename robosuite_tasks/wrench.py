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
from numba import njit

from phaforce_bench.lib.constants import WRENCH_WINDOW

H_W = WRENCH_WINDOW  # H_w: wrench-history window length in control steps (~1.5 s at 24 Hz)
GRAVITY_Z = -9.81
GRAVITY = np.array([0.0, 0.0, GRAVITY_Z])


@njit(cache=True)
def _add_tcp_wrench(sensordata, force_adr, torque_adr, r_site, p_site, r_tcp, p_tcp, com, m_sub, payload_mass,
                    payload_com_tcp, out):
    """Add the external wrench at the TCP, TCP frame, to `out` (6,); compiled, it runs at every substep.

    r_site, r_tcp (9,): row-major rotations of the sensor and TCP sites; p_site, p_tcp: their positions;
    com: the centre of mass of the subtree below the sensor, of mass m_sub; payload: a declared held tool.
    The sensor reads the parent's (arm's) wrench on the subtree; static balance gives the environment's
    wrench on it: F_ext = -F_sensor - m g, tau_ext = -tau_sensor - r_com x m g (gravity along -z: m g =
    (0, 0, m g_z), so r x m g = m g_z (r_y, -r_x, 0)).
    """
    f = np.empty(3)
    t = np.empty(3)
    for a in range(3):
        f[a] = -(r_site[3 * a] * sensordata[force_adr] + r_site[3 * a + 1] * sensordata[force_adr + 1]
                 + r_site[3 * a + 2] * sensordata[force_adr + 2])
        t[a] = -(r_site[3 * a] * sensordata[torque_adr] + r_site[3 * a + 1] * sensordata[torque_adr + 1]
                 + r_site[3 * a + 2] * sensordata[torque_adr + 2])
    mg = m_sub * GRAVITY_Z
    f[2] -= mg
    t[0] -= (com[1] - p_site[1]) * mg
    t[1] -= -(com[0] - p_site[0]) * mg
    if payload_mass > 0.0:
        mg = payload_mass * GRAVITY_Z
        f[2] -= mg
        r = np.empty(2)  # the payload's centre of mass (x, y; z does not enter r x m g) from the sensor
        for a in range(2):
            r[a] = p_tcp[a] + (r_tcp[3 * a] * payload_com_tcp[0] + r_tcp[3 * a + 1] * payload_com_tcp[1]
                               + r_tcp[3 * a + 2] * payload_com_tcp[2]) - p_site[a]
        t[0] -= r[1] * mg
        t[1] -= -r[0] * mg
    d = np.empty(3)  # p_site - p_tcp: moves the moment to the TCP
    for a in range(3):
        d[a] = p_site[a] - p_tcp[a]
    t[0] += d[1] * f[2] - d[2] * f[1]
    t[1] += d[2] * f[0] - d[0] * f[2]
    t[2] += d[0] * f[1] - d[1] * f[0]
    for a in range(3):  # R_tcp^T
        out[a] += r_tcp[a] * f[0] + r_tcp[3 + a] * f[1] + r_tcp[6 + a] * f[2]
        out[3 + a] += r_tcp[a] * t[0] + r_tcp[3 + a] * t[1] + r_tcp[6 + a] * t[2]
    return out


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
        # Views into MjData, valid for its lifetime (MuJoCo never reallocates its arrays).
        self._sensordata = data.sensordata
        self._frames = (data.site_xmat[ft_site], data.site_xpos[ft_site], data.site_xmat[tcp_site],
                        data.site_xpos[tcp_site], data.subtree_com[gripper_body])

    def set_payload(self, mass, com_tcp=(0.0, 0.0, 0.0)):
        """Declare a held tool (kg, centre of mass in the TCP frame) whose weight is compensated too."""
        if not np.isfinite(mass) or mass < 0:
            raise ValueError(f"payload mass={mass!r}: expected a finite value >= 0 kg")
        self.payload_mass = float(mass)
        self.payload_com_tcp = np.asarray(com_tcp, dtype=np.float64)

    def _add_reading(self, out):
        return _add_tcp_wrench(self._sensordata, self.force_adr, self.torque_adr, *self._frames,
                               self.model.body_subtreemass[self.gripper_body], self.payload_mass,
                               self.payload_com_tcp, out)

    def instantaneous(self):
        """External wrench (6,) = (F, tau) at the TCP in the TCP frame, from the current sensordata."""
        return self._add_reading(np.zeros(6))

    def reset(self):
        """Fill the history with the current reading (like padding by repetition at episode start)."""
        self._sum[:] = 0.0
        self._count = 0
        self.last = self.instantaneous()
        self._buffer[:] = self.last
        self._head = 0

    def accumulate(self):
        """Add this physics substep's reading to the running control-period average."""
        self._add_reading(self._sum)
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
