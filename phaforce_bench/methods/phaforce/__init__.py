"""PhaForce (paper Sec. III): the contact-aware phase predictor CAP, the dual-gated Slow diffusion planner with
orthogonal residual injection, and the phase-routed Fast residual corrector.

The project's own method, found through the method registry like every baseline (setup.cfg entry points
`phaforce`, `phaforce_wo_pb`, `phaforce_wo_ori`, `phaforce_wo_fast`); the library layer never imports it.
"""
