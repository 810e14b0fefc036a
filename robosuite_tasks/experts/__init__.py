"""Scripted, force-aware experts: one per task."""
