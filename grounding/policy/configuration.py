"""The policy's settings (light: no torch; the values live in :mod:`grounding.config`)."""

from grounding.config import DEFAULT_VIEWS, PolicyConfig

#: ``PolicyConfig.head`` -> the head's class (see :mod:`grounding.policy.heads`), as "module:class"
#: so that the command line lists the names without importing torch
POLICY_HEADS = {"regression": "grounding.policy.heads:RegressionHead", "flow": "grounding.policy.heads:FlowHead"}

__all__ = ["DEFAULT_VIEWS", "POLICY_HEADS", "PolicyConfig"]
