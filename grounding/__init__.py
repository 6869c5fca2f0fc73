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

from grounding.baselines import FrameGraph, FramePlan, gsr_graph, uvd_graph, uvd_subgoals
from grounding.data import FrameStore, downsample, node_targets, split_episodes
from grounding.train import TrainConfig, Trained, loss_curves_png, save_bytes, train_predictor, train_reachability
from grounding.visual_plan import Grounder, GroundingError, Models, Subgoal, VisualPlan, strip_png

__all__ = ["FrameGraph", "FramePlan", "FrameStore", "Grounder", "GroundingError", "Models", "Subgoal",
           "TrainConfig", "Trained", "VisualPlan", "downsample", "gsr_graph", "loss_curves_png", "node_targets",
           "save_bytes", "split_episodes", "strip_png", "train_predictor", "train_reachability", "uvd_graph",
           "uvd_subgoals"]
