from collections import deque

import numpy as np
import pytest

from pddl_out import factored_model
from planners import GraphIndex, astar_factored, synthetic_graph
from symbolize.graph import ObjectInfo, build_graph


def bfs_length(index, start, goal):
    terms = index.goal_terms(goal)
    seen, q = {start: 0}, deque([start])
    while q:
        i = q.popleft()
        if index.satisfies(i, terms):
            return seen[i]
        for j in index.succ[i]:
            if j not in seen:
                seen[j] = seen[i] + 1
                q.append(j)
    return None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_astar_is_optimal_on_random_graphs(seed):
    g = synthetic_graph(300, seed=seed, edge_prob=0.5)
    index = GraphIndex(g)
    rng = np.random.default_rng(seed)
    for _ in range(40):
        a, b = int(rng.integers(300)), int(rng.integers(300))
        k = int(rng.integers(1, len(g.objects) + 1))
        goal = {o: g.nodes[b].state[o] for o in list(g.objects)[:k]}  # partial goals too
        r = index.astar(a, goal)
        expected = bfs_length(index, a, goal)
        assert (r.path is None) == (expected is None)
        if r.path is not None:
            assert len(r.path) - 1 == expected
            assert index.satisfies(r.path[-1], index.goal_terms(goal))
            assert all(b in index.succ[a] for a, b in zip(r.path, r.path[1:]))


def test_partial_goal_and_expansions():
    objs = {"bowl": ObjectInfo(["t", "s"]), "stove": ObjectInfo(["off", "on"])}
    kf = [("demo_0", 0, {"bowl": "t", "stove": "off"}), ("demo_0", 9, {"bowl": "t", "stove": "on"}),
          ("demo_0", 19, {"bowl": "s", "stove": "on"}), ("demo_0", 29, {"bowl": "s", "stove": "off"})]
    index = GraphIndex(build_graph(objs, kf))
    r = index.astar(0, {"bowl": "s"})
    assert [index.ids[i] for i in r.path] == ["n0", "n1", "n2"] and r.expanded >= 2
    assert index.astar(0, {"bowl": "t"}).path == [0]  # already satisfied
    assert index.astar(3, {"stove": "on"}).path is None  # n3 is a dead end


def test_factored_astar_passes_through_unobserved_states():
    objs = {o: ObjectInfo(["0", "1"]) for o in "abc"}

    def st(a, b, c):
        return {"a": a, "b": b, "c": c}

    kf = [("demo_0", 0, st("0", "0", "0")), ("demo_0", 5, st("1", "0", "0")),
          ("demo_1", 0, st("0", "1", "1")), ("demo_1", 5, st("1", "1", "1")),
          ("demo_2", 0, st("0", "0", "0")), ("demo_2", 5, st("0", "1", "0"))]
    g = build_graph(objs, kf)
    model = factored_model(g)
    r = astar_factored(model, st("0", "0", "0"), {"a": "1", "b": "1", "c": "0"})
    assert r.solved and r.path == [st("0", "0", "0"), st("0", "1", "0"), st("1", "1", "0")]
    assert GraphIndex(g).node_of(st("1", "1", "0")) is None
