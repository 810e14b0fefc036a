"""The PhaForce paper's own numbers (real robot, Sec. IV), transcribed from its tables, for printing *beside* the
simulation's: never mixed into them. Success rates in %, 20 trials per cell; None where the paper prints "--".

Sources in phaforce.tex: Table "main" (success rates), Tables "wipe_id" / "wipe_ood" (wiping), Table "ablation".
"""

TASK_COLUMNS = ("charger", "usb", "drawer", "wipe-id", "wipe-ood")

# method -> success rate (%) per task, then the paper's average
MAIN = {
    "dp": {"charger": 20, "usb": 15, "drawer": 60, "wipe-id": 95, "wipe-ood": 0, "avg": 38},
    "dp_force": {"charger": 20, "usb": 20, "drawer": 50, "wipe-id": 85, "wipe-ood": 0, "avg": 35},
    "rdp": {"charger": 50, "usb": 55, "drawer": 65, "wipe-id": 85, "wipe-ood": 75, "avg": 66},
    "phaforce": {"charger": 80, "usb": 85, "drawer": 85, "wipe-id": 95, "wipe-ood": 85, "avg": 86},
}

# task -> method -> (SR %, wiping score, mean F_n in N, over-pressure %, under-pressure %)
WIPING = {
    "wipe-id": {
        "dp": (95, 0.80, 17.3, 21.5, 7.4),
        "dp_force": (85, 0.75, 17.0, 16.8, 5.6),
        "rdp": (85, 0.65, 13.6, 5.7, 2.3),
        "phaforce_wo_fast": (95, 0.70, 15.1, 14.3, 5.0),
        "phaforce": (95, 0.85, 12.3, 4.5, 2.0),
    },
    "wipe-ood": {
        "dp": (0, None, 46.2, 85.3, None),
        "dp_force": (0, None, 44.6, 86.7, None),
        "rdp": (75, 0.65, 9.2, 7.2, 0.22),
        "phaforce_wo_fast": (0, None, 48.3, 80.3, None),
        "phaforce": (85, 0.75, 14.3, 7.0, 0.34),
    },
}

# method -> (USB SR %, Wipe-OOD SR %, wiping score on Wipe-OOD)
ABLATION = {
    "phaforce_wo_pb": (25, 45, 0.60),
    "phaforce_wo_ori": (35, 60, 0.45),
    "phaforce_wo_fast": (50, 0, None),
    "phaforce": (85, 85, 0.75),
}
