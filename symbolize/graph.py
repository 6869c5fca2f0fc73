"""The symbolic transition graph and its JSON form (``symbols/graph.json``, see DESIGN.md)."""

from __future__ import annotations

import json
from collections import Counter, defaultdict
from dataclasses import dataclass, field

GRAPH_VERSION = 1


@dataclass
class ObjectInfo:
    states: list[str]
    silhouette: float | None = None


@dataclass
class Node:
    id: str
    state: dict[str, str]
    count: int = 0


@dataclass
class Edge:
    src: str
    dst: str
    count: int = 0
    episodes: int = 0  # in how many episodes the transition was seen (an addition to DESIGN)


@dataclass
class Keyframe:
    episode: str
    t: int
    node: str


@dataclass
class SymbolicGraph:
    """Nodes = combinations of object states seen at keyframes; edges = observed transitions."""

    objects: dict[str, ObjectInfo]
    nodes: list[Node]
    edges: list[Edge]
    keyframes: list[Keyframe] = field(default_factory=list)
    version: int = GRAPH_VERSION

    # ---- queries
    def node(self, node_id: str) -> Node:
        for n in self.nodes:
            if n.id == node_id:
                return n
        raise KeyError(node_id)

    def node_of(self, state: dict[str, str]) -> Node | None:
        for n in self.nodes:
            if n.state == state:
                return n
        return None

    def successors(self) -> dict[str, list[str]]:
        out: dict[str, list[str]] = {n.id: [] for n in self.nodes}
        for e in self.edges:
            out[e.src].append(e.dst)
        return out

    # ---- JSON
    def to_dict(self) -> dict:
        return {
            "version": self.version,
            "objects": {o: {"states": info.states, "silhouette": info.silhouette} for o, info in self.objects.items()},
            "nodes": [{"id": n.id, "state": n.state, "count": n.count} for n in self.nodes],
            "edges": [{"src": e.src, "dst": e.dst, "count": e.count, "episodes": e.episodes} for e in self.edges],
            "keyframes": [{"episode": k.episode, "t": k.t, "node": k.node} for k in self.keyframes],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1) + "\n"

    @classmethod
    def from_dict(cls, d: dict) -> "SymbolicGraph":
        if not isinstance(d, dict):
            raise ValueError(f"graph.json must hold a JSON object, not {type(d).__name__}")
        if d.get("version") != GRAPH_VERSION:
            raise ValueError(f"graph.json version {d.get('version')!r} is not supported (expected {GRAPH_VERSION})")
        try:
            g = cls(
                objects={o: ObjectInfo([str(s) for s in v["states"]], v.get("silhouette"))
                         for o, v in d["objects"].items()},
                nodes=[Node(str(n["id"]), dict(n["state"]), int(n.get("count", 0))) for n in d["nodes"]],
                edges=[Edge(str(e["src"]), str(e["dst"]), int(e.get("count", 0)), int(e.get("episodes", 0)))
                       for e in d["edges"]],
                keyframes=[Keyframe(str(k["episode"]), int(k["t"]), str(k["node"])) for k in d.get("keyframes", [])],
            )
        except (KeyError, TypeError, AttributeError, ValueError) as e:
            raise ValueError(f"graph.json is malformed: missing or bad field {e}") from None
        g.check()
        return g

    def check(self) -> None:
        """Raise ValueError (one line) unless names are usable and nodes, edges and keyframes agree."""
        from sim.names import BadNameError, check_name

        if not self.objects:
            raise ValueError("graph.json is malformed: no objects")
        try:
            for o, info in self.objects.items():
                check_name(o)
                if not info.states or len(set(info.states)) != len(info.states):
                    raise ValueError(f"graph.json is malformed: object {o!r} has no or repeated states")
                for st in info.states:
                    check_name(st, "state name")
        except BadNameError as e:
            raise ValueError(f"graph.json: {e}") from None
        ids = [n.id for n in self.nodes]
        if not ids or len(set(ids)) != len(ids):
            raise ValueError("graph.json is malformed: no nodes, or a node id used twice")
        for n in self.nodes:
            if set(n.state) != set(self.objects) or any(n.state[o] not in self.objects[o].states for o in n.state):
                raise ValueError(f"graph.json is malformed: node {n.id} does not give one known state per object")
        known = set(ids)
        for e in self.edges:
            if e.src not in known or e.dst not in known:
                raise ValueError(f"graph.json is malformed: edge {e.src} -> {e.dst} names an unknown node")
        for k in self.keyframes:
            if k.node not in known:
                raise ValueError(f"graph.json is malformed: keyframe {k.episode}:{k.t} names an unknown node")

    @classmethod
    def from_json(cls, text: str) -> "SymbolicGraph":
        try:
            d = json.loads(text)
        except ValueError as e:
            raise ValueError(f"graph.json is not JSON ({e})") from None
        return cls.from_dict(d)


def build_graph(objects: dict[str, ObjectInfo], keyframes: list[tuple[str, int, dict[str, str]]]) -> SymbolicGraph:
    """Graph from keyframes ``(episode, t, state)`` in episode and time order."""
    ids: dict[tuple, str] = {}
    nodes: list[Node] = []
    kfs: list[Keyframe] = []
    for ep, t, state in keyframes:
        key = tuple(state[o] for o in objects)
        if key not in ids:
            ids[key] = f"n{len(ids)}"
            nodes.append(Node(ids[key], dict(state), 0))
        node = nodes[int(ids[key][1:])]
        node.count += 1
        kfs.append(Keyframe(ep, int(t), node.id))
    counts: Counter = Counter()
    episodes: dict[tuple[str, str], set[str]] = defaultdict(set)
    order: list[tuple[str, str]] = []
    for a, b in zip(kfs, kfs[1:]):
        if a.episode == b.episode and a.node != b.node:
            pair = (a.node, b.node)
            if pair not in counts:
                order.append(pair)
            counts[pair] += 1
            episodes[pair].add(a.episode)
    edges = [Edge(s, d, counts[(s, d)], len(episodes[(s, d)])) for s, d in order]
    return SymbolicGraph(objects, nodes, edges, kfs)
