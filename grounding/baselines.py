"""The paper's graph baselines, on the same reachability network as Vis2Plan.

GSR
    A graph over (every ``stride``-th) dataset frame: the dataset's own temporal edges plus an edge
    from each frame to the ``k`` frames R says it reaches best (R >= a threshold); the current image
    and the goal image are connected the same way, and the plan is the shortest path.
UVD-graph
    Subgoals from UVD's decomposition of every episode (walking back from the end, a new subgoal
    where the smoothed embedding distance to the current subgoal stops decreasing), then a graph
    over those subgoals built as for GSR.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d

from grounding.data import FrameStore
from grounding.nets import to_tensor
from grounding.visual_plan import GroundingError, Models, Subgoal


@dataclass
class FramePlan:
    subgoals: list[Subgoal]
    time_s: float
    found: bool


def _embed(models: Models, store: FrameStore, idx: np.ndarray, batch: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    phis, psis = [], []
    with torch.no_grad():
        for s in range(0, len(idx), batch):
            x = to_tensor(store.images[idx[s:s + batch]])
            phis.append(models.reach.phi(x).numpy())
            psis.append(models.reach.psi(x).numpy())
    return np.concatenate(phis), np.concatenate(psis)


class FrameGraph:
    """Frames as nodes; temporal edges within episodes and top-k reachability edges."""

    def __init__(self, store: FrameStore, models: Models, frames: np.ndarray, k: int = 5,
                 threshold: float | None = None, chunk: int = 2048):
        self.store = store
        self.models = models
        self.frames = np.asarray(frames, np.int64)  # sorted frame indices
        self.k = k
        self.phi, self.psi = _embed(models, store, self.frames)
        m = models.metrics.get("reachability", {})
        self.threshold = threshold if threshold is not None else m.get("positives_median", models.delta)
        n = len(self.frames)
        ep = np.searchsorted(store.offsets, self.frames, side="right") - 1
        self.succ: list[list[int]] = [[] for _ in range(n)]
        for i in range(n - 1):  # the dataset's own edges
            if ep[i] == ep[i + 1]:
                self.succ[i].append(i + 1)
        for s in range(0, n, chunk):  # reachability edges, top-k per frame
            R = self.phi[s:s + chunk] @ self.psi.T
            for r in range(R.shape[0]):
                R[r, s + r] = -np.inf
            top = np.argpartition(-R, min(k, n - 1) - 1, axis=1)[:, :k] if n > k else np.tile(np.arange(n), (R.shape[0], 1))
            for r in range(R.shape[0]):
                for j in top[r]:
                    if R[r, j] >= self.threshold and j not in self.succ[s + r]:
                        self.succ[s + r].append(int(j))

    def plan(self, image48: np.ndarray, goal48: np.ndarray, max_subgoals: int | None = None) -> FramePlan:
        t0 = time.perf_counter()
        with torch.no_grad():
            phi_cur = self.models.reach.phi(to_tensor(image48[None]))[0].numpy()
            psi_goal = self.models.reach.psi(to_tensor(goal48[None]))[0].numpy()
        start_r = self.psi @ phi_cur
        goal_r = self.phi @ psi_goal
        starts = np.argsort(-start_r)[: self.k]
        ends = set(int(j) for j in np.argsort(-goal_r)[: self.k])
        # BFS from the current image (virtual source) to any frame connected to the goal
        parent = {int(s): -1 for s in starts}
        q = deque(int(s) for s in starts)
        hit = None
        while q:
            i = q.popleft()
            if i in ends:
                hit = i
                break
            for j in self.succ[i]:
                if j not in parent:
                    parent[j] = i
                    q.append(j)
        if hit is None:
            return FramePlan([], time.perf_counter() - t0, False)
        path = [hit]
        while parent[path[-1]] >= 0:
            path.append(parent[path[-1]])
        path = path[::-1]
        if max_subgoals and len(path) > max_subgoals:
            keep = np.unique(np.linspace(0, len(path) - 1, max_subgoals).round().astype(int))
            path = [path[i] for i in keep]
        subgoals = []
        prev_phi = phi_cur
        for i in path:
            ep, t = self.store.locate(int(self.frames[i]))
            subgoals.append(Subgoal("", int(self.frames[i]), ep, t, float(prev_phi @ self.psi[i])))
            prev_phi = self.phi[i]
        return FramePlan(subgoals, time.perf_counter() - t0, True)


def gsr_graph(store: FrameStore, models: Models, stride: int = 4, exclude: set[str] | None = None,
              k: int = 5) -> FrameGraph:
    frames = [np.arange(store.offsets[e], store.offsets[e + 1], stride) for e, ep in enumerate(store.episodes)
              if ep not in (exclude or set())]
    if not frames:
        raise GroundingError("no frames to build the GSR graph from")
    return FrameGraph(store, models, np.concatenate(frames), k)


def uvd_subgoals(emb: np.ndarray, sigma: float = 2.0, min_gap: int = 8, tol: float = 0.0) -> list[int]:
    """UVD decomposition of one episode's embeddings (T, D): subgoal frame indices, ascending.

    From the current subgoal g (first the last frame), walk back while the smoothed distance to
    g keeps growing; where it stops, that frame is the previous subgoal."""
    e = gaussian_filter1d(np.asarray(emb, np.float64), sigma, axis=0, mode="nearest")
    g = len(e) - 1
    out = [g]
    while g > 0:
        d = np.linalg.norm(e[:g + 1] - e[g], axis=1)
        t = g - 1
        while t > 0 and (d[t - 1] >= d[t] - tol or g - t < min_gap):
            t -= 1
        if t <= 0:
            break
        out.append(t)
        g = t
    return sorted(out)


def uvd_graph(store: FrameStore, models: Models, exclude: set[str] | None = None, k: int = 5) -> FrameGraph:
    picks = []
    for e, ep in enumerate(store.episodes):
        if ep in (exclude or set()):
            continue
        idx = np.arange(store.offsets[e], store.offsets[e + 1])
        _, psi = _embed(models, store, idx)
        picks.append(idx[uvd_subgoals(psi)])
    if not picks:
        raise GroundingError("no frames to build the UVD graph from")
    return FrameGraph(store, models, np.concatenate(picks), k)


def goal_frame(grounder, image: np.ndarray, play, goal: dict[str, str]) -> np.ndarray:
    """A goal image for the frame-graph baselines, which need one: of the keyframes showing
    ``goal``, the one R rates most reachable from ``image``."""
    graph = grounder.graph
    nodes = {n.id for n in graph.nodes if all(n.state[o] == s for o, s in goal.items())}
    pool = [k for k in graph.keyframes if k.node in nodes]
    if not pool:
        raise GroundingError(f"no dataset frame shows {', '.join(f'{o}={s}' for o, s in goal.items())} "
                             "to serve as the goal image")
    r = [grounder.reachability(image, play.image(k.episode, k.t)) for k in pool]
    k = pool[int(np.argmax(r))]
    return play.image(k.episode, k.t)


def frame_plan_dict(fp: FramePlan, delta: float, node_at) -> dict:
    """The JSON form of a baseline's plan; ``node_at(episode, t)`` names each subgoal's node (None
    when the frame hides an object)."""
    return {"symbolic": [], "subgoals": [{"node": node_at(s.episode, s.t), "episode": s.episode, "t": s.t,
                                          "reachability": round(s.reachability, 4)} for s in fp.subgoals],
            "delta": round(delta, 4), "time_s": round(fp.time_s, 6)}
