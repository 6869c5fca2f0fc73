"""Grounding: next-state predictor, reachability network, visual plans, baselines (and, later, the
goal-conditioned policy and the closed loop).

Public API::

    TrainConfig, train_predictor, train_reachability   Stage 2 training with held-out metrics
    FrameStore                                          every dataset frame, downsampled, in memory
    Models, Grounder, VisualPlan                        Stage 3: image + goal -> visual subgoals
    gsr_graph, uvd_graph, FrameGraph                    the paper's graph baselines
    strip_png, loss_curves_png                          pictures
    GroundingError                                      bad input, one line
"""

from sim.lazy import lazy_exports

#: public name -> the module that defines it, imported on first use (see sim.lazy)
_EXPORTS = {
    "FrameGraph": "grounding.baselines",
    "FramePlan": "grounding.baselines",
    "FrameStore": "grounding.data",
    "Grounder": "grounding.visual_plan",
    "GroundingError": "grounding.visual_plan",
    "Models": "grounding.visual_plan",
    "Subgoal": "grounding.visual_plan",
    "TrainConfig": "grounding.config",
    "Trained": "grounding.train",
    "VisualPlan": "grounding.visual_plan",
    "downsample": "grounding.data",
    "gsr_graph": "grounding.baselines",
    "loss_curves_png": "grounding.train",
    "node_targets": "grounding.data",
    "save_bytes": "grounding.train",
    "split_episodes": "grounding.data",
    "strip_png": "grounding.visual_plan",
    "train_predictor": "grounding.train",
    "train_reachability": "grounding.train",
    "uvd_graph": "grounding.baselines",
    "uvd_subgoals": "grounding.baselines",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
