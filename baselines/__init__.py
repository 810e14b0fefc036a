"""Baseline policies (DP, DP force-concat, RDP); added by the policy issues."""
