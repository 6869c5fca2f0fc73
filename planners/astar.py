"""A* over the symbolic graph (and over the factored model's state space).

The heuristic is the number of goal objects whose state differs from the goal, divided by the
most objects any edge changes: admissible and consistent with unit edge costs.  Any node that
satisfies the (partial) goal ends the search.  The graph is compiled once into integer adjacency
lists so that a query on the kitchen graph takes microseconds; it is also the symbolic planner
inside the closed loop.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from itertools import count

from pddl_out.factored import FactoredModel, Operator
from symbolize.graph import SymbolicGraph


@dataclass
class SearchResult:
    """What both searches return: ``path`` from the start to a goal, None if there is none (node
    indices for :meth:`GraphIndex.astar`, states for :func:`astar_factored`), the nodes expanded,
    and for the factored search the operators along the path."""

    path: list | None
    expanded: int
    operators: list[Operator] | None = None

    @property
    def solved(self) -> bool:
        return self.path is not None


class GraphIndex:
    """The graph as integer adjacency lists, for fast repeated queries."""

    def __init__(self, graph: SymbolicGraph, multi_change_penalty: float | None = None):
        """``multi_change_penalty``: with a value, edges cost the number of objects they change plus
        that much for every object beyond the first (so that plans prefer one change per step);
        without, every edge costs 1 (plan length, as the PDDL planners count it)."""
        self.graph = graph
        self.objects = list(graph.objects)
        self.ids = [n.id for n in graph.nodes]
        self.index = {nid: i for i, nid in enumerate(self.ids)}
        self.states: list[tuple[str, ...]] = [tuple(n.state[o] for o in self.objects) for n in graph.nodes]
        self.by_state = {s: i for i, s in enumerate(self.states)}
        self.succ: list[list[int]] = [[] for _ in self.ids]
        self.cost: list[list[float]] = [[] for _ in self.ids]
        most = 1
        for e in graph.edges:
            a, b = self.index[e.src], self.index[e.dst]
            k = sum(x != y for x, y in zip(self.states[a], self.states[b]))
            if b not in self.succ[a]:
                self.succ[a].append(b)
                self.cost[a].append(1.0 if multi_change_penalty is None else k + multi_change_penalty * (k - 1))
            most = max(most, k)
        self.max_change = most
        self.weighted = multi_change_penalty is not None

    def node_of(self, state: dict[str, str]) -> int | None:
        return self.by_state.get(tuple(state[o] for o in self.objects))

    def goal_terms(self, goal: dict[str, str]) -> list[tuple[int, str]]:
        return [(self.objects.index(o), s) for o, s in goal.items()]

    def satisfies(self, i: int, terms: list[tuple[int, str]]) -> bool:
        s = self.states[i]
        return all(s[k] == v for k, v in terms)

    def goal_nodes(self, goal: dict[str, str]) -> list[int]:
        terms = self.goal_terms(goal)
        return [i for i in range(len(self.ids)) if self.satisfies(i, terms)]

    def astar(self, start: int, goal: dict[str, str]) -> SearchResult:
        """Shortest path (fewest edges) from node ``start`` to any node satisfying ``goal``."""
        terms = self.goal_terms(goal)
        states, succ, costs = self.states, self.succ, self.cost
        # unit costs: an edge fixes at most max_change objects; weighted: each fixed object costs >= 1
        mc = 1.0 if self.weighted else float(self.max_change)

        def h(i: int) -> float:
            s = states[i]
            return sum(1 for k, v in terms if s[k] != v) / mc

        g = {start: 0}
        parent = {start: -1}
        tie = count()
        heap = [(h(start), 0, next(tie), start)]
        closed = set()
        expanded = 0
        while heap:
            _, neg_g, _, i = heapq.heappop(heap)
            if i in closed:
                continue
            s = states[i]
            if all(s[k] == v for k, v in terms):
                path = [i]
                while parent[path[-1]] >= 0:
                    path.append(parent[path[-1]])
                return SearchResult(path[::-1], expanded)
            closed.add(i)
            expanded += 1
            for j, c in zip(succ[i], costs[i]):
                gj = g[i] + c
                if j not in closed and gj < g.get(j, 1 << 30):
                    g[j] = gj
                    parent[j] = i
                    # ties on f go to the deeper node: it is closer to the goal
                    heapq.heappush(heap, (gj + h(j), -gj, next(tie), j))
        return SearchResult(None, expanded)

    def reachable(self, start: int) -> set[int]:
        seen, stack = {start}, [start]
        while stack:
            for j in self.succ[stack.pop()]:
                if j not in seen:
                    seen.add(j)
                    stack.append(j)
        return seen


def astar_factored(model: FactoredModel, init: dict[str, str], goal: dict[str, str], limit: int = 10**6) -> SearchResult:
    """A* over the state combinations the factored operators reach (observed or not)."""
    most = max([len(op.changes) for op in model.operators] + [1])

    def h(s: dict[str, str]) -> float:
        return sum(1 for o, v in goal.items() if s[o] != v) / most

    start = model.as_tuple(init)
    g = {start: 0}
    parent: dict[tuple, tuple | None] = {start: None}
    via: dict[tuple, Operator] = {}
    tie = count()
    heap = [(h(init), 0, next(tie), start)]
    closed = set()
    expanded = 0
    while heap and expanded < limit:
        _, _, _, t = heapq.heappop(heap)
        if t in closed:
            continue
        s = model.as_dict(t)
        if all(s[o] == v for o, v in goal.items()):
            seq, ops = [t], []
            while parent[seq[-1]] is not None:
                ops.append(via[seq[-1]])
                seq.append(parent[seq[-1]])
            return SearchResult([model.as_dict(x) for x in seq[::-1]], expanded, ops[::-1])
        closed.add(t)
        expanded += 1
        for op, nxt in model.successors(s):
            u = model.as_tuple(nxt)
            gu = g[t] + 1
            if u not in closed and gu < g.get(u, 1 << 30):
                g[u] = gu
                parent[u] = t
                via[u] = op
                heapq.heappush(heap, (gu + h(nxt), -gu, next(tie), u))
    return SearchResult(None, expanded)
