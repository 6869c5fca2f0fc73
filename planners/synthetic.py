"""Synthetic symbolic graphs of any size, shaped like learned ones (for speed benchmarks and tests).

Nodes are random distinct combinations of ``objects`` objects with ``states`` states each; two
nodes that differ in exactly one object are joined, each direction kept with ``edge_prob``.
"""

from __future__ import annotations

import math

import numpy as np

from symbolize.graph import Edge, Keyframe, Node, ObjectInfo, SymbolicGraph


def synthetic_graph(n_nodes: int, states: int = 3, objects: int | None = None, edge_prob: float = 0.8,
                    seed: int = 0) -> SymbolicGraph:
    rng = np.random.default_rng(seed)
    k = objects or max(2, math.ceil(math.log(n_nodes * 1.5) / math.log(states)))
    space = states ** k
    if n_nodes > space:
        raise ValueError(f"{n_nodes} nodes do not fit in {states}^{k} combinations")
    codes = rng.choice(space, size=n_nodes, replace=False)
    digits = np.array([(codes // states ** j) % states for j in range(k)]).T  # (n, k)
    names = [f"o{j}" for j in range(k)]
    objs = {o: ObjectInfo([f"s{v}" for v in range(states)]) for o in names}
    nodes = [Node(f"n{i}", {o: f"s{d}" for o, d in zip(names, row)}, 1) for i, row in enumerate(digits)]
    edges = []
    for j in range(k):
        # nodes equal everywhere but in object j share a key
        key = codes - digits[:, j] * states ** j
        order = np.argsort(key, kind="stable")
        sk = key[order]
        start = 0
        for end in range(1, len(order) + 1):
            if end == len(order) or sk[end] != sk[start]:
                group = order[start:end]
                for a in group:
                    for b in group:
                        if a != b and rng.random() < edge_prob:
                            edges.append(Edge(f"n{a}", f"n{b}", 1, 1))
                start = end
    kfs = [Keyframe("demo_0", 0, nodes[0].id)]
    return SymbolicGraph(objs, nodes, edges, kfs)
