"""Planners: A* over the symbolic graph, PDDL planners, plan validation and comparison."""
