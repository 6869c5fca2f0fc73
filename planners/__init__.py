"""Planners: A* over the symbolic graph, PDDL planners, plan validation and comparison.

Public API::

    solve(graph, encoding, init, goal, planner, ...)  -> PlanResult (the stage's entry point)
    compare(graph, queries, planners, encodings, ...) -> rows for the comparison table
    GraphIndex                                        the compiled graph; .astar(start, goal)
    astar_factored(model, init, goal)                 A* over the factored model's states
    PLANNERS, check_planner, PlannerError             planner names, validation, bad requests
    summarize(rows)                                   per planner and encoding: solved, valid, median time
    timing_png(rows)                                  the comparison plot (PNG bytes)
"""

from sim.lazy import lazy_exports

#: public name -> the module that defines it, imported on first use (see sim.lazy)
_EXPORTS = {
    "GraphIndex": "planners.astar",
    "MAX_TIMEOUT": "planners.request",
    "PLANNERS": "planners.solver",
    "PlanFileError": "planners.solver",
    "PlanResult": "planners.result",
    "PlanStep": "planners.result",
    "PlannerError": "planners.request",
    "SearchResult": "planners.astar",
    "astar_factored": "planners.astar",
    "check_planner": "planners.solver",
    "check_timeout": "planners.request",
    "compare": "planners.comparison",
    "read_ipc_plan": "planners.solver",
    "solve": "planners.solver",
    "split_planners": "planners.request",
    "synthetic_graph": "planners.synthetic",
    "summarize": "planners.comparison",
    "timing_png": "planners.comparison",
    "why_unsolvable": "planners.solver",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
