"""Vis2Plan's visual plans: symbolic plan -> real dataset images, chosen by reachability.

1. C(O_t) gives the top-k candidates for the next node (and the labeler, when it can see the
   objects, says which node the current image is in);
2. the symbolic planner plans from each candidate to the goal; the shortest plan wins;
3. for each node of the plan the candidate frames are that node's keyframes in the dataset (their
   phi and psi computed once, when the grounder is built); a beam search picks the sequence that
   maximizes the sum of R over consecutive pairs, from the current image to the last subgoal,
   subject to R >= delta (the paper prints the inequality backwards; R >= delta is meant).
"""

from __future__ import annotations

import io
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from grounding.data import FrameStore, downsample
from grounding.nets import Predictor, Reachability, to_tensor
from planners.astar import GraphIndex
from symbolize.graph import SymbolicGraph


class GroundingError(ValueError):
    """Bad input to grounding (no frames for a goal, a wrong image, missing models); one line."""


@dataclass
class Models:
    """The trained predictor and reachability network with their thresholds."""

    predictor: Predictor
    reach: Reachability
    node_ids: list[str]  # predictor classes
    delta: float  # min R over positive pairs
    delta_quantile: float  # a low quantile of R over positive pairs
    image_size: int
    metrics: dict = field(default_factory=dict)

    @classmethod
    def from_checkpoints(cls, predictor_ckpt: dict, reach_ckpt: dict) -> "Models":
        pc, rc = predictor_ckpt["config"], reach_ckpt["config"]
        pred = Predictor(len(predictor_ckpt["node_ids"]), pc["image_size"], pc["width"], 128)
        pred.load_state_dict(predictor_ckpt["state_dict"])
        reach = Reachability(rc["image_size"], rc["width"], rc["embed_dim"])
        reach.load_state_dict(reach_ckpt["state_dict"])
        if pc["image_size"] != rc["image_size"]:
            raise GroundingError("the predictor and the reachability network were trained on different image sizes")
        m = reach_ckpt["metrics"]
        return cls(pred.eval(), reach.eval(), list(predictor_ckpt["node_ids"]), m["delta"], m["delta_quantile"],
                   pc["image_size"], {"predictor": predictor_ckpt["metrics"], "reachability": m})


@dataclass
class Subgoal:
    node: str
    index: int  # frame index in the FrameStore
    episode: str
    t: int
    reachability: float  # R from the previous image (the current one for the first subgoal)


@dataclass
class VisualPlan:
    nodes: list[str]  # symbolic plan: the nodes to reach, in order
    subgoals: list[Subgoal]
    delta: float
    feasible: bool  # every consecutive R >= delta
    time_s: float
    candidates: list[tuple[str, float]] = field(default_factory=list)  # C's top-k (node, probability)
    current_node: str | None = None

    def to_dict(self, graph: SymbolicGraph | None = None, aliases: dict | None = None) -> dict:
        """The JSON form; with ``graph``, each symbolic step's action is named as in the PDDL
        (``bowl_s0_to_s1``) and carries its state."""
        names = None
        if graph is not None:
            from pddl_out.encoding import Names

            names = Names(graph, aliases or {})
        symbolic, prev = [], self.current_node
        for n in self.nodes:
            st = graph.node(n).state if graph is not None else {}
            action = names.step(prev, n) if names is not None else n
            symbolic.append({"action": action, "state": st, "observed": True, "node": n})
            prev = n
        return {"symbolic": symbolic,
                "subgoals": [{"node": s.node, "episode": s.episode, "t": s.t, "reachability": round(s.reachability, 4)}
                             for s in self.subgoals],
                "delta": round(self.delta, 4), "feasible": self.feasible, "time_s": round(self.time_s, 6),
                "candidates": [{"node": n, "p": round(p, 4)} for n, p in self.candidates],
                "current_node": self.current_node}


class Grounder:
    """Plans and grounds from any image of the scene to a goal (a partial assignment of states)."""

    def __init__(self, graph: SymbolicGraph, store: FrameStore, models: Models, beam: int = 16, top_k: int = 3,
                 delta: str = "min", exclude_episodes: set[str] | None = None, multi_change_penalty: float = 0.5,
                 occlusion: dict | None = None, max_occlusion: float = 0.15):
        """``occlusion`` maps (episode, t) of keyframes to how much the robot hides the objects
        (:func:`grounding.data.keyframe_occlusion`); keyframes above ``max_occlusion`` are not used
        as subgoals unless a node has no other."""
        if [n.id for n in graph.nodes] != models.node_ids:
            raise GroundingError("the trained predictor does not match this run's graph; retrain with vis2plan train")
        self.graph = graph
        self.store = store
        self.models = models
        # an edge that changes two objects at once is usually a stable state the symbolizer missed;
        # a plan should take the two one-object steps instead, each of which one skill executes
        self.index = GraphIndex(graph, multi_change_penalty)
        self.beam = beam
        self.top_k = top_k
        self.delta = models.delta if delta == "min" else models.delta_quantile
        exclude = exclude_episodes or set()
        # candidate frames of every node: its keyframes (stable, clean views), phi/psi precomputed
        cands: dict[str, list[int]] = {n.id: [] for n in graph.nodes}
        hidden: dict[str, list[int]] = {n.id: [] for n in graph.nodes}
        for k in graph.keyframes:
            if k.episode not in exclude and k.episode in store.episodes:
                clear = occlusion is None or occlusion.get((k.episode, k.t), 0.0) <= max_occlusion
                (cands if clear else hidden)[k.node].append(store.index(k.episode, k.t))
        for n in cands:
            if not cands[n]:
                cands[n] = hidden[n]
        self.candidates = {n: np.array(v, np.int64) for n, v in cands.items()}
        allc = np.unique(np.concatenate([v for v in self.candidates.values() if len(v)] or [np.zeros(0, np.int64)]))
        self._pos = {int(i): j for j, i in enumerate(allc)}
        with torch.no_grad():
            x = to_tensor(store.images[allc]) if len(allc) else torch.zeros(0, 3, store.size, store.size)
            self.phi = models.reach.phi(x).numpy() if len(allc) else np.zeros((0, 1))
            self.psi = models.reach.psi(x).numpy() if len(allc) else np.zeros((0, 1))
        self._cand_rows = {n: np.array([self._pos[int(i)] for i in v], np.int64) for n, v in self.candidates.items()}

    # ------------------------------------------------------------------ perception
    def prepare(self, image: np.ndarray) -> torch.Tensor:
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise GroundingError(f"expected an RGB uint8 image (H, W, 3), got {img.dtype} {img.shape}")
        if img.shape[0] != self.store.size:
            img = downsample(img, self.store.size)
        return to_tensor(img[None])

    def perceive(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(probabilities over nodes from C, phi of the image)."""
        x = self.prepare(image)
        with torch.no_grad():
            p = torch.softmax(self.models.predictor(x), 1)[0].numpy()
            phi = self.models.reach.phi(x)[0].numpy()
        return p, phi

    def reachability(self, image_a: np.ndarray, image_b: np.ndarray) -> float:
        with torch.no_grad():
            return float(self.models.reach.phi(self.prepare(image_a))[0] @ self.models.reach.psi(self.prepare(image_b))[0])

    # ------------------------------------------------------------------ planning
    def symbolic_plan(self, probs: np.ndarray, goal: dict[str, str], current_node: str | None = None,
                      solve_path=None, prefer: str | None = None) -> tuple[list[str], list[tuple[str, float]]]:
        """Nodes to reach (not including the current one), from the best of C's candidates.

        ``solve_path(node_id, goal) -> [node ids from node_id] | None`` replaces A* (a PDDL planner).
        ``prefer``: among equally short plans, the one whose first step is this node (the step under
        way): two orders of the same two steps tie, and C's probabilities, which change as the arm
        moves, would otherwise flip the plan between them from one chunk to the next."""
        order = np.argsort(-probs)
        if current_node is not None:
            # the next state must be one observed transition away from where the labeler says we are
            ci = self.index.index[current_node]
            allowed = set(self.index.succ[ci]) | {ci}
            order = [i for i in order if self.index.index[self.models.node_ids[i]] in allowed]
        cands = [(self.models.node_ids[i], float(probs[i])) for i in order[: self.top_k]]
        options = list(cands) + ([(current_node, 1.0)] if current_node and current_node not in dict(cands) else [])
        best = None
        for node, p in options:
            if solve_path is None:
                r = self.index.astar(self.index.index[node], goal)
                path = [self.index.ids[i] for i in r.path] if r.solved else None
            else:
                path = solve_path(node, goal)
            if path is None:
                continue
            if node == current_node:
                path = path[1:]  # already there
            # the whole plan's cost from where the labeler says we are: a candidate two objects away
            # costs its edge's multi-change penalty like any later step (costing it 1 made a rarely
            # seen two-object step tie with two one-object steps, and the plan flip between them)
            steps = [self.index.index[n] for n in ([current_node] if current_node is not None else []) + path]
            cost = sum(self.index.cost[a][self.index.succ[a].index(b)] for a, b in zip(steps, steps[1:]))
            cost += 1 if current_node is None else 0  # reaching the candidate itself, from nowhere known
            key = (cost, not path or path[0] != prefer, -p)
            if best is None or key < best[0]:
                best = (key, path)
        if best is None:
            raise GroundingError(f"the goal cannot be reached from any of C's candidate next states "
                                 f"({', '.join(n for n, _ in cands)})")
        self._check_path(current_node, best[1], goal)
        return best[1], cands

    def _check_path(self, current_node: str | None, path: list[str], goal: dict[str, str]) -> None:
        """A symbolic plan, whoever made it, must follow observed transitions and end in the goal."""
        steps = ([current_node] if current_node else []) + list(path)
        for a, b in zip(steps, steps[1:]):
            if self.index.index[b] not in self.index.succ[self.index.index[a]]:
                raise GroundingError(f"the symbolic plan steps from {a} to {b}, which no observed transition does")
        end = self.graph.node(steps[-1]).state if steps else {}
        if not steps or any(end.get(o) != s for o, s in goal.items()):
            raise GroundingError(f"the symbolic plan ends in {steps[-1] if steps else 'nothing'}, not in the goal")

    def ground(self, phi_current: np.ndarray, nodes: list[str]) -> tuple[list[Subgoal], bool]:
        """Beam search over candidate frames maximizing sum R subject to R >= delta."""
        if not nodes:
            return [], True
        for n in nodes:
            if len(self._cand_rows[n]) == 0:
                raise GroundingError(f"node {n} ({self.graph.node(n).state}) has no dataset frames to ground it")
        big = 1e6  # a violated constraint costs more than any sum of R
        rows0 = self._cand_rows[nodes[0]]
        r = self.psi[rows0] @ phi_current
        score = r - big * (r < self.delta)
        keep = np.argsort(-score)[: self.beam]
        beams = [([int(rows0[k])], float(score[k]), [float(r[k])]) for k in keep]
        for n in nodes[1:]:
            rows = self._cand_rows[n]
            last = np.array([b[0][-1] for b in beams])
            R = self.phi[last] @ self.psi[rows].T  # (beam, m)
            total = np.array([b[1] for b in beams])[:, None] + R - big * (R < self.delta)
            flat = np.argsort(-total, axis=None)[: self.beam]
            bi, ci = np.unravel_index(flat, total.shape)
            beams = [(beams[b][0] + [int(rows[c])], float(total[b, c]), beams[b][2] + [float(R[b, c])])
                     for b, c in zip(bi, ci)]
        seq, _, rs = beams[0]
        allc = np.array(sorted(self._pos), np.int64)
        subgoals = []
        for n, row, rv in zip(nodes, seq, rs):
            idx = int(allc[row])
            ep, t = self.store.locate(idx)
            subgoals.append(Subgoal(n, idx, ep, t, rv))
        return subgoals, all(rv >= self.delta for rv in rs)

    def plan(self, image: np.ndarray, goal: dict[str, str], current_node: str | None = None,
             solve_path=None, prefer: str | None = None) -> VisualPlan:
        """Visual plan from ``image`` to ``goal``; ``current_node`` is the labeler's view of the image;
        ``prefer`` breaks ties between equally short plans (see ``symbolic_plan``)."""
        t0 = time.perf_counter()
        probs, phi = self.perceive(image)
        if current_node is not None and self.index.satisfies(self.index.index[current_node],
                                                              self.index.goal_terms(goal)):
            return VisualPlan([], [], self.delta, True, time.perf_counter() - t0, [], current_node)
        nodes, cands = self.symbolic_plan(probs, goal, current_node, solve_path, prefer)
        subgoals, ok = self.ground(phi, nodes)
        return VisualPlan(nodes, subgoals, self.delta, ok, time.perf_counter() - t0, cands, current_node)


def strip_png(current: np.ndarray, frames: list[np.ndarray], captions: list[str], title: str = "") -> bytes:
    """The current image followed by the subgoal frames, captioned."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = 1 + len(frames)
    fig, axes = plt.subplots(1, n, figsize=(2.1 * n, 2.6), squeeze=False)
    for ax, img, cap in zip(axes[0], [current] + list(frames), ["current"] + list(captions)):
        ax.imshow(img)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(cap, fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()
