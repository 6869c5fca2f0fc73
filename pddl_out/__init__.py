"""PDDL export: SymbolicGraph -> unified-planning Problem -> PDDL files; the goal language.

Public API::

    parse_goal(text, states, aliases)   goal expression -> {object: state}
    StateResolver                       goals / initial states from text, nodes, frames, images
    encode(graph, encoding, init, goal) the unified-planning Problem (graph | factored) and name map
    factored_model(graph)               the factored operators, their evidence, what they make reachable
    explain_rows(encoded)               operator table for --explain
    GoalError, EncodeError              bad input, one-line messages
"""

from sim.lazy import lazy_exports

#: public name -> the module that defines it, imported on first use (see sim.lazy)
_EXPORTS = {
    "Change": "pddl_out.factored",
    "ENCODINGS": "pddl_out.encoding",
    "EncodeError": "pddl_out.encoding",
    "Encoded": "pddl_out.encoding",
    "FactoredModel": "pddl_out.factored",
    "GoalError": "pddl_out.goal",
    "Names": "pddl_out.encoding",
    "Operator": "pddl_out.factored",
    "StateResolver": "pddl_out.states",
    "Step": "pddl_out.encoding",
    "describe": "pddl_out.goal",
    "encode": "pddl_out.encoding",
    "explain_rows": "pddl_out.encoding",
    "factored_model": "pddl_out.factored",
    "parse_goal": "pddl_out.goal",
    "read_image": "pddl_out.states",
    "write_image": "pddl_out.states",
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
