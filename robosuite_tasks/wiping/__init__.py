"""Wiping tasks "wipe-id" and "wipe-ood" (paper Sec. IV-B (iv), (v)): wipe a board at a regulated normal force.

constants (geometry, physics, thresholds, PHASES), objects (sponge and board MJCF), env (Wiping,
WipingOOD), labels (label_wiping), metrics (wiping_score, wiping_metrics), expert (WipingExpert),
validity (ood_replays), spec (WIPE_ID, WIPE_OOD: the declarations).
"""
