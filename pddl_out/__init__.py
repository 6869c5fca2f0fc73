"""PDDL export: SymbolicGraph -> unified-planning Problem -> PDDL files; the goal language.

Public API::

    parse_goal(text, states, aliases)   goal expression -> {object: state}
    StateResolver                       goals / initial states from text, nodes, frames, images
    encode(graph, encoding, init, goal) the unified-planning Problem (graph | factored) and name map
    factored_model(graph)               the factored operators, their evidence, what they make reachable
    explain_rows(encoded)               operator table for --explain
    GoalError, EncodeError              bad input, one-line messages
"""

from pddl_out.encode import ENCODINGS, EncodeError, Encoded, Names, Step, encode, explain_rows
from pddl_out.factored import Change, FactoredModel, Operator, factored_model
from pddl_out.goal import GoalError, describe
from pddl_out.goal import resolve as parse_goal
from pddl_out.states import StateResolver, read_image, write_image

__all__ = ["ENCODINGS", "Change", "EncodeError", "Encoded", "FactoredModel", "GoalError", "Names", "Operator",
           "StateResolver", "Step", "describe", "encode", "explain_rows", "factored_model", "parse_goal",
           "read_image", "write_image"]
