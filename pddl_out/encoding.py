"""SymbolicGraph -> unified-planning Problem -> PDDL, in two encodings.

``graph``
    Faithful to the observed graph: one ground action per observed edge, guarded by a fluent that
    says which node the world is in, so a plan is exactly a path in the graph.
``factored``
    One action per observed kind of change (see :mod:`pddl_out.factored`).  Its negative
    preconditions are compiled into complementary ``not_...`` fluents with unified-planning's
    negative-conditions remover, so that STRIPS-only planners such as pyperplan read the files.

Both encodings state facts as ``(state <object> <value>)`` over typed constants (objects of type
``thing``, their states or aliases of type ``value``) and the graph encoding says where the world
is with ``(in <node>)``: with two lifted predicates Fast Downward finds its invariants in
milliseconds, where dozens of 0-ary predicates took it most of a second.  Names are readable:
values are state ids or aliases, nodes are named by their states, graph actions by their change and
the context it happened in.  :meth:`Encoded.step` maps a planner's action name back to the graph.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import unified_planning as up
from unified_planning.engines import CompilationKind
from unified_planning.io import PDDLWriter
from unified_planning.shortcuts import BoolType, Compiler, Fluent, InstantaneousAction, Not, Object, Problem, UserType

from pddl_out.factored import Change, FactoredModel, Operator, change_of, factored_model
from pddl_out.goal import GoalError, describe
from sim.names import short
from symbolize.graph import SymbolicGraph

ENCODINGS = ("graph", "factored")
up.shortcuts.get_environment().credits_stream = None  # no banner on every planner call


class EncodeError(ValueError):
    """A problem that cannot be encoded (e.g. an initial state that is not a graph node)."""


def _ident(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_]", "_", text)
    return s if s and s[0].isalpha() else f"x_{s}"


#: names of the encodings' own types, fluents and problem, which no object, value, node or action may take
_RESERVED = ("thing", "value", "node", "state", "in", "vis2plan_graph", "vis2plan_factored")
#: PDDL's own words, which parsers refuse as names (a dataset may well call an object "object")
_KEYWORDS = ("and", "or", "not", "imply", "exists", "forall", "when", "either", "object", "define", "domain",
             "problem", "assign", "increase", "decrease", "maximize", "minimize", "oneof", "number", "at",
             "over", "start", "end", "all", "always", "sometime", "within", "preference")


@dataclass
class Names:
    """Readable, unique PDDL names for objects, object states, nodes and changes.

    Names come from the dataset and the user (objects, aliases) and may hold anything printable;
    :func:`_ident` keeps letters, digits and ``_``, and a name that would clash with one already
    given (case-insensitively, as PDDL reads names) gets a ``_2``, ``_3``... suffix.  Objects are
    named first, then values, nodes and actions, in the graph's order, so names are reproducible.
    """

    graph: SymbolicGraph
    aliases: dict[str, dict[str, str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._taken: set[str] = {r.lower() for r in _RESERVED + _KEYWORDS}
        self._given: dict[tuple, str] = {}
        for o in self.graph.objects:
            self._name(("thing", o), _ident(o))
        for o, info in self.graph.objects.items():
            for s in info.states:
                self._name(("value", _ident(self.label(o, s))), _ident(self.label(o, s)))

    def _name(self, key: tuple, base: str) -> str:
        if key not in self._given:
            name, k = base, 2
            while name.lower() in self._taken:
                name, k = f"{base}_{k}", k + 1
            self._taken.add(name.lower())
            self._given[key] = name
        return self._given[key]

    def label(self, obj: str, state: str) -> str:
        return self.aliases.get(obj, {}).get(state, state)

    def thing(self, obj: str) -> str:
        """The PDDL constant of an object."""
        return self._given[("thing", obj)]

    def value(self, obj: str, state: str) -> str:
        """The PDDL constant of a state: its alias, or its id (shared by objects with that label)."""
        return self._given[("value", _ident(self.label(obj, state)))]

    def fluent(self, obj: str, state: str) -> str:
        return _ident(f"{self.thing(obj)}_{self.label(obj, state)}")

    def assignment(self, state: dict[str, str], sep: str = "_") -> str:
        return sep.join(self.fluent(o, s) for o, s in state.items())

    def step(self, src: str | None, dst: str) -> str:
        """The action of a plan's step from node ``src`` to node ``dst`` (``dst`` itself where the
        step has no known start)."""
        return self.change(change_of(self.graph, src, dst)) if src is not None else dst

    def node(self, node_id: str) -> str:
        return self._name(("node", node_id), _ident(self.assignment(self.graph.node(node_id).state, "__")))

    def change(self, changes: tuple[Change, ...], context: dict[str, str] | None = None) -> str:
        """The action that makes ``changes`` (in ``context``, for the graph encoding's actions)."""
        base = "_and_".join(_ident(f"{self.thing(c.obj)}_{self.label(c.obj, c.src)}_to_{self.label(c.obj, c.dst)}")
                            for c in changes)
        if context is not None:
            base = f"{base}__when__{self.assignment(context) or 'always'}"
        return self._name(("action", changes, tuple(sorted((context or {}).items())) if context is not None else None),
                          _ident(base))

    def check_unique(self) -> None:
        """Two states of one object must not share a PDDL name (their aliases are the user's to change)."""
        for o, info in self.graph.objects.items():
            seen: dict[str, str] = {}
            for s in info.states:
                v = self.value(o, s)
                if v in seen:
                    raise EncodeError(f"states {seen[v]} and {s} of {short(o)} both get the PDDL name {v!r}; "
                                      "give one of them another alias in symbols/aliases.toml")
                seen[v] = s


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
        return _sorted_constants(self.writer.get_domain())

    def problem_text(self) -> str:
        return _sorted_constants(self.writer.get_problem())

    def step(self, pddl_name: str) -> Step:
        """The step behind an action name in the written PDDL (as a planner returns it)."""
        try:
            item = self.writer.get_item_named(pddl_name.lower() if pddl_name not in self.steps else pddl_name)
        except (KeyError, up.exceptions.UPException):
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


_TYPED_NAMES = re.compile(r"^(\s+)([^()\s;][^()]*?) - (\S+)\s*$")


def _sorted_constants(text: str) -> str:
    """unified-planning lists :constants / :objects in set order; sort them so files are reproducible."""
    out, inside = [], False
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("(:constants") or stripped.startswith("(:objects"):
            inside = True
        elif inside and stripped.startswith(")"):
            inside = False
        m = _TYPED_NAMES.match(line) if inside else None
        if m:
            line = f"{m.group(1)}{' '.join(sorted(m.group(2).split()))} - {m.group(3)}"
        out.append(line)
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


def _state_fluents(names: Names, problem: Problem) -> dict[tuple[str, str], object]:
    """``(state ?x - thing ?v - value)`` and its ground atoms, one per object state."""
    thing, value = UserType("thing"), UserType("value")
    state = Fluent("state", BoolType(), x=thing, v=value)
    problem.add_fluent(state, default_initial_value=False)
    things = {o: Object(names.thing(o), thing) for o in names.graph.objects}
    values: dict[str, Object] = {}
    for o, info in names.graph.objects.items():
        for s in info.states:
            v = names.value(o, s)
            values.setdefault(v, Object(v, value))
    problem.add_objects(list(things.values()) + list(values.values()))
    return {(o, s): state(things[o], values[names.value(o, s)])
            for o, info in names.graph.objects.items() for s in info.states}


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
        node_t = UserType("node")
        inside = Fluent("in", BoolType(), n=node_t)
        problem.add_fluent(inside, default_initial_value=False)
        node_objs = {n.id: Object(names.node(n.id), node_t) for n in graph.nodes}
        problem.add_objects(list(node_objs.values()))
        at = {nid: inside(obj) for nid, obj in node_objs.items()}
        for e in graph.edges:
            ch = change_of(graph, e.src, e.dst)
            context = {o: s for o, s in graph.node(e.src).state.items() if o not in {c.obj for c in ch}}
            name = names.change(ch, context)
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
