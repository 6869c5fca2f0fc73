"""The policy's settings (light: no torch; the values live in :mod:`grounding.config`)."""

from grounding.config import ACTION_SPACES, DEFAULT_VIEWS, GRIPPER_LOSSES, POLICY_ENCODERS, PolicyConfig

#: ``PolicyConfig.head`` -> the head's class (see :mod:`grounding.policy.heads`), as "module:class"
#: so that the command line lists the names without importing torch
POLICY_HEADS = {"regression": "grounding.policy.heads:RegressionHead", "flow": "grounding.policy.heads:FlowHead"}

__all__ = ["ACTION_SPACES", "DEFAULT_VIEWS", "GRIPPER_LOSSES", "POLICY_ENCODERS", "POLICY_HEADS", "PolicyConfig"]
