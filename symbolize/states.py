"""Object states: agglomerative clustering of each object's keyframe features (keyframes that the
images show in one state kept together), the number of clusters chosen by silhouette score, and a
KNN classifier that labels every frame."""

from __future__ import annotations

import warnings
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


def cluster_object(X: np.ndarray, cfg: SymbolizeConfig, groups: np.ndarray | None = None,
                   parts: np.ndarray | None = None) -> ObjectClusters:
    """Cluster keyframe features ``X`` (N, D), rows in keyframe order (episode, time).

    ``groups`` (N,) ties keyframes that the images show in one state (see
    :attr:`symbolize.rest_views.RestViews.same`): each group gets one label, and keyframes are
    compared by the mean distance between their groups, so that what differs between the members
    of a group (a pan standing on the stove or not) cannot split a state.

    ``parts`` (N, P) describes the object's parts (:func:`symbolize.parts.part_descriptors`, NaN
    where hidden): two keyframes are then as far apart as the mean of their features' distance
    and their parts' distance on what both show (a stove on with a pan hiding its burner is near
    a stove on by its knob alone), and states must lie ``min_separation`` apart on features and
    parts together.
    """
    n = len(X)
    scores: dict[int, float] = {}
    best_k, best_labels, best_score = 1, np.zeros(n, np.int64), None
    if n >= 3 and np.ptp(X, axis=0).max() > 1e-9:
        D = _group_distances(X, groups, parts)
        n_groups = n if groups is None else len(np.unique(groups))
        found: dict[int, np.ndarray] = {}
        apart = _with_parts(X, parts)  # what two states must lie apart on
        for k in range(2, min(cfg.max_states, n_groups - 1) + 1):
            labels = AgglomerativeClustering(n_clusters=k, metric="precomputed", linkage=cfg.linkage).fit_predict(D)
            if len(np.unique(labels)) < 2 or _min_separation(apart, labels) < cfg.min_separation:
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


def _group_distances(X: np.ndarray, groups: np.ndarray | None, parts: np.ndarray | None = None) -> np.ndarray:
    """(N, N) cosine distances between keyframes, averaged with their parts' distances where they
    have parts both show; with ``groups``, the mean distance between the keyframes' groups
    (members of a group are then alike to everything else)."""
    D = np.clip(cosine_distances(X), 0.0, 2.0)
    if parts is not None:
        P, both = _shared_cosine_distances(parts)
        D = np.where(both, (D + P) / 2, D)
    if groups is not None and len(np.unique(groups)) < len(X):
        from scipy.sparse import csr_matrix

        _, g = np.unique(groups, return_inverse=True)
        size = np.bincount(g)
        M = csr_matrix((1.0 / size[g], (np.arange(len(X)), g)), shape=(len(X), len(size)))
        D = np.asarray((M.T @ (M.T @ D).T))[g][:, g]  # D is symmetric: M^T D M
    np.fill_diagonal(D, 0.0)
    return D


def _shared_cosine_distances(parts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(D, defined)``: cosine distances between rows of ``parts`` over the columns both rows
    show (not NaN), every column standardized over the rows that show it; ``defined`` where the
    two rows share at least one column."""
    V = ~np.isnan(parts)
    with np.errstate(all="ignore"):  # a column no row shows: mean and std 0
        mean = np.nan_to_num(np.nanmean(parts, 0))
        std = np.nan_to_num(np.nanstd(parts, 0))
    A = np.where(V, (np.nan_to_num(parts) - mean) / np.where(std > 1e-9, std, 1.0), 0.0)
    W = V.astype(np.float64)
    dot = A @ A.T
    sq = (A * A) @ W.T  # |a_i|^2 over the columns row j shows
    norm = np.sqrt(sq * sq.T)
    cos = np.divide(dot, norm, out=np.ones_like(dot), where=norm > 1e-12)
    defined = (W @ W.T) > 0
    return np.clip(1.0 - cos, 0.0, 2.0), defined


def _with_parts(X: np.ndarray, parts: np.ndarray | None) -> np.ndarray:
    """``X`` with ``parts`` (NaN where hidden) beside it as one more feature block of unit variance
    (a stove's state shows by its parts more than by its features at large)."""
    if parts is None or np.isnan(parts).all():
        return X
    with warnings.catch_warnings():  # a column no row shows
        warnings.simplefilter("ignore", RuntimeWarning)
        spread = np.sqrt(np.nansum(np.nanvar(parts, 0)))
        B = (parts - np.nanmean(parts, 0)) / (spread if spread > 1e-12 else 1.0)
    return np.concatenate([X, B], 1)


def _min_separation(X: np.ndarray, labels: np.ndarray) -> float:
    """Smallest Euclidean distance between two cluster centroids, each over the rows that show a
    column (NaN: hidden)."""
    with warnings.catch_warnings():  # a column no row of a cluster shows: no difference there
        warnings.simplefilter("ignore", RuntimeWarning)
        C = np.nan_to_num(np.stack([np.nanmean(X[labels == k], 0) for k in np.unique(labels)]))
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
