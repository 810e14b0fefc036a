"""`phaforce-bench run`: one command from demonstrations to the paper's tables (plan -> scheduler -> report)."""
