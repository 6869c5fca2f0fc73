"""Object states: agglomerative clustering of each object's keyframe features (keyframes that the
images show in one state kept together), the number of clusters chosen by silhouette score, and a
KNN classifier that labels every frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from sklearn.cluster import AgglomerativeClustering
from sklearn.metrics import silhouette_score
from sklearn.metrics.pairwise import cosine_distances
from sklearn.neighbors import KNeighborsClassifier

from symbolize.config import SymbolizeConfig


@dataclass
class ObjectClusters:
    """The discovered states of one object."""

    states: list[str]  # "s0", "s1", ... in order of first appearance
    labels: np.ndarray  # (N,) state index of each keyframe
    silhouette: float | None  # of the chosen clustering (None for a single state)
    scores: dict[int, float] = field(default_factory=dict)  # silhouette for every k tried
    #: (N,) per keyframe, the frame of its episode whose view of the object was clustered (its rest
    #: view, see :mod:`symbolize.rest_views`); None: the keyframes themselves
    views: np.ndarray | None = None


def cluster_object(X: np.ndarray, cfg: SymbolizeConfig, groups: np.ndarray | None = None) -> ObjectClusters:
    """Cluster keyframe features ``X`` (N, D), rows in keyframe order (episode, time).

    ``groups`` (N,) ties keyframes that the images show in one state (see
    :attr:`symbolize.rest_views.RestViews.same`): each group gets one label, and keyframes are
    compared by the mean distance between their groups, so that what differs between the members
    of a group (a pan standing on the stove or not) cannot split a state.
    """
    n = len(X)
    scores: dict[int, float] = {}
    best_k, best_labels, best_score = 1, np.zeros(n, np.int64), None
    if n >= 3 and np.ptp(X, axis=0).max() > 1e-9:
        D = _group_distances(X, groups)
        n_groups = n if groups is None else len(np.unique(groups))
        found: dict[int, np.ndarray] = {}
        for k in range(2, min(cfg.max_states, n_groups - 1) + 1):
            labels = AgglomerativeClustering(n_clusters=k, metric="precomputed", linkage=cfg.linkage).fit_predict(D)
            if len(np.unique(labels)) < 2 or _min_separation(X, labels) < cfg.min_separation:
                continue  # clusters this close are one state seen with noise, not two states
            scores[k] = float(silhouette_score(D, labels, metric="precomputed"))
            found[k] = labels
        if scores and max(scores.values()) >= cfg.min_silhouette:
            # the fewest states whose silhouette is within tolerance of the best (Occam's razor)
            top = max(scores.values())
            best_k = min(k for k, v in scores.items() if v >= top - cfg.silhouette_tolerance)
            best_labels, best_score = found[best_k], scores[best_k]
    # name states by first appearance, so that s0 is the state the data starts in
    order = list(dict.fromkeys(best_labels.tolist()))
    remap = {old: new for new, old in enumerate(order)}
    labels = np.array([remap[v] for v in best_labels.tolist()], np.int64)
    return ObjectClusters([f"s{i}" for i in range(best_k)], labels,
                          None if best_score is None else round(best_score, 4), scores)


def _group_distances(X: np.ndarray, groups: np.ndarray | None) -> np.ndarray:
    """(N, N) cosine distances between keyframes; with ``groups``, the mean distance between the
    keyframes' groups (members of a group are then alike to everything else)."""
    D = np.clip(cosine_distances(X), 0.0, 2.0)
    if groups is not None and len(np.unique(groups)) < len(X):
        from scipy.sparse import csr_matrix

        _, g = np.unique(groups, return_inverse=True)
        size = np.bincount(g)
        M = csr_matrix((1.0 / size[g], (np.arange(len(X)), g)), shape=(len(X), len(size)))
        D = np.asarray((M.T @ (M.T @ D).T))[g][:, g]  # D is symmetric: M^T D M
    np.fill_diagonal(D, 0.0)
    return D


def _min_separation(X: np.ndarray, labels: np.ndarray) -> float:
    """Smallest Euclidean distance between two cluster centroids."""
    C = np.stack([X[labels == k].mean(0) for k in np.unique(labels)])
    d = np.linalg.norm(C[:, None] - C[None], axis=-1)
    return float(d[np.triu_indices(len(C), 1)].min())


class StateLabeler:
    """Labels frames with object states: per object, KNN over the normalized keyframe features."""

    def __init__(self, train: dict[str, tuple[np.ndarray, np.ndarray]], k: int):
        self.k = k
        self.train = train
        self._knn = {}
        for obj, (X, y) in train.items():
            knn = KNeighborsClassifier(n_neighbors=min(k, len(X)), metric="cosine")
            knn.fit(X, y)
            self._knn[obj] = knn

    @property
    def objects(self) -> list[str]:
        return list(self.train)

    def predict(self, obj: str, X: np.ndarray) -> np.ndarray:
        """State index per row of normalized features; -1 where the object is not visible."""
        out = np.full(len(X), -1, np.int16)
        ok = ~np.isnan(X).any(1)
        if ok.any():
            out[ok] = self._knn[obj].predict(X[ok])
        return out

    def predict_proba(self, obj: str, X: np.ndarray) -> np.ndarray:
        return self._knn[obj].predict_proba(X)
