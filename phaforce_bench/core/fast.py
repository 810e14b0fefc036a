"""How per-step Fast residuals become the executed pose: T_t = T_t^slow o Delta T_t^fast.

The paper leaves open how the residual twist delta_xi_t (a per-step increment, the teacher's
alpha * wrench) turns into the executed offset. We integrate the increments with a leak that acts
only out of contact,

    lambda_t = 1 - (1 - lambda) (1 - p_t^c),
    xi_t = lambda_t * xi_{t-1} + delta_xi_t,     Delta T_t^fast = twist_to_pose_increment(xi_t),

so in contact a persistent force error keeps moving the tool until it vanishes (pure integral
action: an OOD board 3 cm higher is absorbed by xi_z growing to ~3 cm with no steady force error),
while in free space the offset decays back to the slow plan with time constant 1 / (1 - lambda)
control steps (lambda = 0.995: 200 steps = 8.3 s at 24 Hz). A leak that acted in contact too would
leave a steady error (1 - lambda) xi / alpha: 3.4 N for the raised board. The offset is bounded
(5 cm, 0.35 rad) so a wrong corrector cannot drive the arm away.
"""

import numpy as np

from phaforce_bench.lib.geometry import mat_to_pose, pose_to_mat, se3_compose, twist_to_pose_increment

DEFAULT_LEAK = 0.995  # lambda
MAX_OFFSET_TRANSLATION = 0.05  # m
MAX_OFFSET_ROTATION = 0.35  # rad


class ResidualIntegrator:
    """Leaky integral of the Fast corrector's residual twists, composed onto the slow pose."""

    def __init__(self, leak=DEFAULT_LEAK, max_translation=MAX_OFFSET_TRANSLATION, max_rotation=MAX_OFFSET_ROTATION):
        if not (0.0 <= leak <= 1.0):
            raise ValueError(f"leak={leak!r}: expected a value in [0, 1]")
        self.leak = leak
        self.max_translation = max_translation
        self.max_rotation = max_rotation
        self.offset = np.zeros(6)  # xi_t, TCP frame

    def reset(self):
        self.offset[:] = 0.0

    def update(self, delta_xi, contact_prob=0.0) -> np.ndarray:
        """xi_t = lambda_t xi_{t-1} + delta_xi_t with lambda_t = 1 - (1 - lambda)(1 - p_t^c), bounded; returns xi_t (6,)."""
        delta_xi = np.asarray(delta_xi, dtype=np.float64)
        if delta_xi.shape != (6,) or not np.all(np.isfinite(delta_xi)):
            raise ValueError(f"fast residual {delta_xi!r}: expected 6 finite values (x y z roll pitch yaw)")
        if not (0.0 <= contact_prob <= 1.0):
            raise ValueError(f"contact_prob={contact_prob!r}: expected a probability in [0, 1]")
        leak = 1.0 - (1.0 - self.leak) * (1.0 - contact_prob)
        off = leak * self.offset + delta_xi
        for sl, bound in ((slice(0, 3), self.max_translation), (slice(3, 6), self.max_rotation)):
            n = np.linalg.norm(off[sl])
            if n > bound:
                off[sl] *= bound / n
        self.offset = off
        return off.copy()

    def compose(self, slow_action) -> np.ndarray:
        """The executed 8-D action: the slow pose composed on the right with the offset (TCP frame)."""
        return compose_residual(slow_action, self.offset)


def compose_residual(slow_action, offset) -> np.ndarray:
    """T = T_slow o twist_to_pose_increment(offset); the gripper width passes through. (8,) -> (8,)."""
    a = np.asarray(slow_action, dtype=np.float64)
    pose = se3_compose(pose_to_mat(a[:3], a[3:7]), twist_to_pose_increment(offset))
    pos, quat = mat_to_pose(pose)
    return np.concatenate((pos, quat, a[7:8]))
