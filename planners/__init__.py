"""Planners: A* over the symbolic graph, PDDL planners, plan validation and comparison.

Public API::

    solve(graph, encoding, init, goal, planner, ...)  -> PlanResult (the stage's entry point)
    compare(graph, queries, planners, encodings, ...) -> rows for the comparison table
    GraphIndex                                        the compiled graph; .astar(start, goal)
    astar_factored(model, init, goal)                 A* over the factored model's states
    PLANNERS, check_planner, PlannerError             planner names, validation, bad requests
    timing_png(rows)                                  the comparison plot (PNG bytes)
"""

from planners.astar import GraphIndex, SearchResult, astar_factored
from planners.compare import compare, timing_png
from planners.result import PlanResult, PlanStep
from planners.synthetic import synthetic_graph
from planners.solver import (MAX_TIMEOUT, PLANNERS, PlanFileError, PlannerError, check_planner, check_timeout,
                             read_ipc_plan, solve, split_planners, why_unsolvable)

__all__ = ["GraphIndex", "MAX_TIMEOUT", "PLANNERS", "PlanFileError", "check_timeout", "split_planners", "PlanResult", "PlanStep", "PlannerError", "SearchResult", "astar_factored",
           "check_planner", "compare", "read_ipc_plan", "solve", "synthetic_graph", "timing_png", "why_unsolvable"]
