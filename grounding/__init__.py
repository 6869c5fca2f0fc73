"""Grounding: predictor, reachability, visual plans, policy, closed loop, baselines."""
