"""The goal-conditioned policy, in the layout LeRobot uses for its policies.

::

    configuration   PolicyConfig, DEFAULT_VIEWS, POLICY_HEADS (light)
    heads           the action heads (regression, flow matching)
    data            PolicyData and the input helpers (gripper close-ups, boxes, robot ids)
    modeling        PolicyNet and Policy (inference)
    training        train_policy, train_ensemble, train_candidates, TrainedPolicy, policy_bytes
"""

from sim.lazy import lazy_exports

#: public name -> the module that defines it, imported on first use (see sim.lazy)
_EXPORTS = {
    "DEFAULT_VIEWS": "grounding.policy.configuration",
    "POLICY_HEADS": "grounding.policy.configuration",
    "make_head": "grounding.policy.heads",
    "PROPRIO_DIM": "grounding.policy.modeling",
    "Policy": "grounding.policy.modeling",
    "PolicyConfig": "grounding.policy.configuration",
    "PolicyData": "grounding.policy.data",
    "PolicyNet": "grounding.policy.modeling",
    "TrainedPolicy": "grounding.policy.training",
    "action_high": "grounding.policy.data",
    "boxes_from_segmentation": "grounding.policy.data",
    "gripper_crop": "grounding.policy.data",
    "policy_bytes": "grounding.policy.training",
    "robot_ids": "sim.layout",
    "train_candidates": "grounding.policy.training",
    "train_ensemble": "grounding.policy.training",
    "train_policy": "grounding.policy.training",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
