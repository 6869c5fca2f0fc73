"""Factored operators learned from the symbolic graph.

One operator per observed kind of change (which objects change, from which state to which).
Its preconditions intersect the contexts in which that change was observed: an unchanged object's
state that held in every observation is a positive precondition, a state that never held is a
negative one.  Plans with these operators may pass through state combinations the data never
showed; :meth:`FactoredModel.reachable` lists them.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from symbolize.graph import SymbolicGraph

State = tuple[str, ...]  # one state id per object, in the graph's object order


@dataclass(frozen=True)
class Change:
    obj: str
    src: str
    dst: str


@dataclass
class Operator:
    """A kind of change with its preconditions and the evidence for it."""

    changes: tuple[Change, ...]
    pre_pos: dict[str, str]  # object -> state that must hold (the changed objects' sources included)
    pre_neg: dict[str, tuple[str, ...]]  # object -> states that must not hold
    transitions: int = 0  # observed transitions of this kind
    episodes: int = 0  # in how many episodes
    contexts: tuple[str, ...] = ()  # graph nodes it was observed from
    edges: tuple[tuple[str, str], ...] = ()

    @property
    def key(self) -> tuple:
        return tuple((c.obj, c.src, c.dst) for c in self.changes)

    def applicable(self, state: dict[str, str]) -> bool:
        return all(state[o] == s for o, s in self.pre_pos.items()) and \
            all(state[o] not in bad for o, bad in self.pre_neg.items())

    def apply(self, state: dict[str, str]) -> dict[str, str]:
        out = dict(state)
        for c in self.changes:
            out[c.obj] = c.dst
        return out


@dataclass
class FactoredModel:
    objects: list[str]
    states: dict[str, list[str]]
    operators: list[Operator]
    observed: set[State] = field(default_factory=set)

    def as_tuple(self, state: dict[str, str]) -> State:
        return tuple(state[o] for o in self.objects)

    def as_dict(self, state: State) -> dict[str, str]:
        return dict(zip(self.objects, state))

    def successors(self, state: dict[str, str]):
        for op in self.operators:
            if op.applicable(state):
                yield op, op.apply(state)

    def reachable(self, starts: list[dict[str, str]] | None = None) -> set[State]:
        """Every combination reachable from ``starts`` (default: every observed node)."""
        frontier = deque(self.as_tuple(s) for s in starts) if starts else deque(sorted(self.observed))
        seen = set(frontier)
        while frontier:
            s = frontier.popleft()
            for _, nxt in self.successors(self.as_dict(s)):
                t = self.as_tuple(nxt)
                if t not in seen:
                    seen.add(t)
                    frontier.append(t)
        return seen

    def unobserved_reachable(self) -> list[dict[str, str]]:
        """Combinations the operators reach from the observed ones that the data never showed."""
        return [self.as_dict(s) for s in sorted(self.reachable() - self.observed)]


def change_of(graph: SymbolicGraph, src: str, dst: str) -> tuple[Change, ...]:
    a, b = graph.node(src).state, graph.node(dst).state
    return tuple(Change(o, a[o], b[o]) for o in graph.objects if a[o] != b[o])


def factored_model(graph: SymbolicGraph) -> FactoredModel:
    """Operators of ``graph``, in order of first observation."""
    objects = list(graph.objects)
    states = {o: list(info.states) for o, info in graph.objects.items()}
    contexts: dict[tuple, list[str]] = {}
    edges: dict[tuple, list[tuple[str, str]]] = {}
    counts: dict[tuple, int] = {}
    for e in graph.edges:
        ch = change_of(graph, e.src, e.dst)
        contexts.setdefault(ch, []).append(e.src)
        edges.setdefault(ch, []).append((e.src, e.dst))
        counts[ch] = counts.get(ch, 0) + e.count
    episodes: dict[tuple, set[str]] = {}
    kfs = graph.keyframes
    for a, b in zip(kfs, kfs[1:]):
        if a.episode == b.episode and a.node != b.node:
            episodes.setdefault(change_of(graph, a.node, b.node), set()).add(a.episode)
    ops = []
    for ch, ctx in contexts.items():
        changed = {c.obj for c in ch}
        pre_pos = {c.obj: c.src for c in ch}
        pre_neg: dict[str, tuple[str, ...]] = {}
        for o in objects:
            if o in changed:
                continue
            seen = {graph.node(n).state[o] for n in ctx}
            if len(seen) == 1:
                pre_pos[o] = next(iter(seen))
            else:
                never = tuple(s for s in states[o] if s not in seen)
                if never:
                    pre_neg[o] = never
        ordered_pos = {o: pre_pos[o] for o in objects if o in pre_pos}
        ops.append(Operator(ch, ordered_pos, pre_neg, counts[ch], len(episodes.get(ch, set())),
                            tuple(dict.fromkeys(ctx)), tuple(edges[ch])))
    observed = {tuple(n.state[o] for o in objects) for n in graph.nodes}
    return FactoredModel(objects, states, ops, observed)
