"""Baseline policies, each a folder with a config and a model (LeRobot's shape).

They are found by name through the `phaforce_bench.methods` entry points (setup.cfg); importing this
package imports nothing.
"""
