"""SymbolicGraph -> unified-planning Problem -> PDDL, in two encodings.

``graph``
    Faithful to the observed graph: one ground action per observed edge, guarded by a fluent that
    says which node the world is in, so a plan is exactly a path in the graph.
``factored``
    One action per observed kind of change (see :mod:`pddl_out.factored`).  Its negative
    preconditions are compiled into complementary ``not_...`` fluents with unified-planning's
    negative-conditions remover, so that STRIPS-only planners such as pyperplan read the files.

Names are readable: fluents are ``<object>_<state or alias>``; graph actions name their change and
the context it happened in.  :meth:`Encoded.step` maps a planner's action name back to the graph.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import unified_planning as up
from unified_planning.engines import CompilationKind
from unified_planning.io import PDDLWriter
from unified_planning.shortcuts import BoolType, Compiler, Fluent, InstantaneousAction, Not, Problem

from pddl_out.factored import Change, FactoredModel, Operator, factored_model
from pddl_out.goal import GoalError, describe
from symbolize.graph import SymbolicGraph

ENCODINGS = ("graph", "factored")
up.shortcuts.get_environment().credits_stream = None  # no banner on every planner call


class EncodeError(ValueError):
    """A problem that cannot be encoded (e.g. an initial state that is not a graph node)."""


def _ident(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_]", "_", text)
    return s if s and s[0].isalpha() else f"x_{s}"


@dataclass
class Names:
    """Readable, unique PDDL names for object states, nodes and changes."""

    graph: SymbolicGraph
    aliases: dict[str, dict[str, str]] = field(default_factory=dict)

    def label(self, obj: str, state: str) -> str:
        return self.aliases.get(obj, {}).get(state, state)

    def fluent(self, obj: str, state: str) -> str:
        return _ident(f"{obj}_{self.label(obj, state)}")

    def assignment(self, state: dict[str, str]) -> str:
        return "_".join(self.fluent(o, s) for o, s in state.items())

    def node_fluent(self, node_id: str) -> str:
        return _ident("in_" + self.assignment(self.graph.node(node_id).state))

    def change(self, changes: tuple[Change, ...]) -> str:
        return "_and_".join(_ident(f"{c.obj}_{self.label(c.obj, c.src)}_to_{self.label(c.obj, c.dst)}")
                            for c in changes)

    def check_unique(self) -> None:
        seen: dict[str, tuple[str, str]] = {}
        for o, info in self.graph.objects.items():
            for s in info.states:
                name = self.fluent(o, s)
                if name in seen:
                    raise EncodeError(f"states {seen[name]} and {(o, s)} both get the PDDL name {name!r}; "
                                      "give one of them another alias in symbols/aliases.toml")
                seen[name] = (o, s)


@dataclass
class Step:
    """What one action of a plan does, in graph terms."""

    action: str
    changes: tuple[Change, ...]
    edge: tuple[str, str] | None = None  # graph encoding
    operator: Operator | None = None  # factored encoding


@dataclass
class Encoded:
    encoding: str
    problem: Problem  # the problem written and solved (negative conditions compiled away)
    source: Problem  # before compilation (readable with negative preconditions)
    steps: dict[str, Step]  # action name in ``source`` -> what it does
    init: dict[str, str]
    goal: dict[str, str]
    names: Names
    model: FactoredModel
    compiled: object | None = None  # unified-planning CompilerResult, if any
    _writer: PDDLWriter | None = None

    @property
    def writer(self) -> PDDLWriter:
        if self._writer is None:
            self._writer = PDDLWriter(self.problem)
        return self._writer

    def domain_text(self) -> str:
        return self.writer.get_domain()

    def problem_text(self) -> str:
        return self.writer.get_problem()

    def step(self, pddl_name: str) -> Step:
        """The step behind an action name in the written PDDL (as a planner returns it)."""
        try:
            item = self.writer.get_item_named(pddl_name.lower() if pddl_name not in self.steps else pddl_name)
        except (KeyError, up.exceptions.UPValueError):
            item = None
        if item is None or not isinstance(item, InstantaneousAction):
            raise EncodeError(f"the plan names an action {pddl_name!r} that this {self.encoding} encoding does not have")
        return self.step_of_action(item)

    def step_of_action(self, action) -> Step:
        """The step behind a unified-planning action of :attr:`problem` (or :attr:`source`)."""
        name = action.name
        if name not in self.steps and self.compiled is not None:
            from unified_planning.plans import ActionInstance

            name = self.compiled.map_back_action_instance(ActionInstance(action)).action.name
        return self.steps[name]


def _state_fluents(names: Names, problem: Problem) -> dict[tuple[str, str], Fluent]:
    out = {}
    for o, info in names.graph.objects.items():
        for s in info.states:
            f = Fluent(names.fluent(o, s), BoolType())
            problem.add_fluent(f, default_initial_value=False)
            out[(o, s)] = f
    return out


def _set_init_goal(problem: Problem, fl: dict, init: dict[str, str], goal: dict[str, str]) -> None:
    for o, s in init.items():
        problem.set_initial_value(fl[(o, s)], True)
    for o, s in goal.items():
        problem.add_goal(fl[(o, s)])


def encode(graph: SymbolicGraph, encoding: str, init: dict[str, str], goal: dict[str, str],
           aliases: dict[str, dict[str, str]] | None = None) -> Encoded:
    """Build the unified-planning problem of ``graph`` from ``init`` (a full assignment) to ``goal``
    (a partial one)."""
    if encoding not in ENCODINGS:
        raise EncodeError(f"unknown encoding {encoding!r}; use {' or '.join(ENCODINGS)}")
    names = Names(graph, aliases or {})
    names.check_unique()
    missing = [o for o in graph.objects if o not in init]
    if missing:
        raise GoalError(f"the initial state must give every object's state; missing: {', '.join(missing)}")
    model = factored_model(graph)
    problem = Problem(f"vis2plan_{encoding}")
    fl = _state_fluents(names, problem)
    steps: dict[str, Step] = {}
    if encoding == "graph":
        node = graph.node_of(init)
        if node is None:
            raise EncodeError(f"initial state {describe(init, aliases)} is not a node of the observed graph; "
                              "use --encoding factored, or an observed state as --init")
        at = {}
        for n in graph.nodes:
            f = Fluent(names.node_fluent(n.id), BoolType())
            problem.add_fluent(f, default_initial_value=False)
            at[n.id] = f
        from pddl_out.factored import change_of

        for e in graph.edges:
            ch = change_of(graph, e.src, e.dst)
            context = {o: s for o, s in graph.node(e.src).state.items() if o not in {c.obj for c in ch}}
            name = _ident(f"{names.change(ch)}__when__{names.assignment(context) or 'always'}")
            a = InstantaneousAction(name)
            a.add_precondition(at[e.src])
            a.add_effect(at[e.src], False)
            a.add_effect(at[e.dst], True)
            for c in ch:
                a.add_effect(fl[(c.obj, c.src)], False)
                a.add_effect(fl[(c.obj, c.dst)], True)
            problem.add_action(a)
            steps[name] = Step(name, ch, edge=(e.src, e.dst))
        problem.set_initial_value(at[node.id], True)
    else:
        for op in model.operators:
            name = names.change(op.changes)
            a = InstantaneousAction(name)
            for o, s in op.pre_pos.items():
                a.add_precondition(fl[(o, s)])
            for o, bad in op.pre_neg.items():
                for s in bad:
                    a.add_precondition(Not(fl[(o, s)]))
            for c in op.changes:
                a.add_effect(fl[(c.obj, c.src)], False)
                a.add_effect(fl[(c.obj, c.dst)], True)
            problem.add_action(a)
            steps[name] = Step(name, op.changes, operator=op)
    _set_init_goal(problem, fl, init, goal)
    solved, compiled = problem, None
    if encoding == "factored" and any(op.pre_neg for op in model.operators):
        with Compiler(problem_kind=problem.kind,
                      compilation_kind=CompilationKind.NEGATIVE_CONDITIONS_REMOVING) as c:
            compiled = c.compile(problem, CompilationKind.NEGATIVE_CONDITIONS_REMOVING)
        solved = compiled.problem
        solved.name = problem.name
    return Encoded(encoding, solved, problem, steps, dict(init), dict(goal), names, model, compiled)


def explain_rows(enc: Encoded) -> list[dict]:
    """The evidence behind every action: what it changes, what it requires, how often it was seen."""
    g = enc.names.graph
    label = enc.names.label
    rows = []
    if enc.encoding == "factored":
        for op in enc.model.operators:
            pre = [f"{o}={label(o, s)}" for o, s in op.pre_pos.items() if o not in {c.obj for c in op.changes}]
            pre += [f"{o}!={label(o, s)}" for o, bad in op.pre_neg.items() for s in bad]
            rows.append({"action": enc.names.change(op.changes),
                         "change": ", ".join(f"{c.obj}: {label(c.obj, c.src)} -> {label(c.obj, c.dst)}" for c in op.changes),
                         "requires": " & ".join(pre) or "-", "transitions": op.transitions, "episodes": op.episodes,
                         "contexts": len(op.contexts)})
    else:
        for e in g.edges:
            step = next(s for s in enc.steps.values() if s.edge == (e.src, e.dst))
            rows.append({"action": step.action, "change": ", ".join(
                f"{c.obj}: {label(c.obj, c.src)} -> {label(c.obj, c.dst)}" for c in step.changes),
                "requires": f"in {e.src}", "transitions": e.count, "episodes": e.episodes, "contexts": 1})
    return rows
