"""The labeller: contact and phase per step, from the recorded signals only (numpy only)."""

import numpy as np

from phaforce_tiny_task.constants import CONTACT_THRESHOLD, PHASES


def label_table_press(signals, geometry):
    """contact: F_n above 2 N; phase: approach before the first contact, press in contact, done after the last."""
    contact = (-signals["wrench"][:, 2] > CONTACT_THRESHOLD).astype(np.int64)
    phase = np.full(len(contact), PHASES.index("approach"), dtype=np.int64)
    touching = np.nonzero(contact)[0]
    if len(touching):
        phase[touching[0]:] = PHASES.index("press")
        phase[touching[-1] + 1:] = PHASES.index("done")
    return contact, phase
