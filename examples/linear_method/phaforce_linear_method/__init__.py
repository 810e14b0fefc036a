"""Linear, method "linear": one linear map from the last observation to the whole action chunk.

An example method package in LeRobot's shape (docs/adding_a_method.md walks through it): configuration_linear
(LinearConfig) and modeling_linear (LinearPolicy, found through the entry point of pyproject.toml).
"""
