"""phaforce-bench: force-aware, contact-rich manipulation benchmark on robosuite (the PhaForce study)."""

__version__ = "0.1.0"
