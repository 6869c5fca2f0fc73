"""Stage 1's public entry point: :func:`symbolize` turns play data into a :class:`Symbols`."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from sim.playdata import PlayData
from symbolize.config import SymbolizeConfig
from symbolize.extract import extract_all
from symbolize.features import get_extractor
from symbolize.graph import ObjectInfo, SymbolicGraph, build_graph
from symbolize.labeler import Labeler
from symbolize.normalize import BlockNormalizer
from symbolize.parts import find_parts, part_descriptors, shows_parts, unlink_unseen
from symbolize.rest_views import RestViews, read_views, rest_views
from symbolize.stable import Curves, finger_width, hold_band, similarity_curves
from symbolize.states import ObjectClusters, cluster_object
from symbolize.tracks import SymbolizeError, TrackSource, make_tracks, track_source

Progress = Callable[[str, int, int], None]


@dataclass
class Symbols:
    """Everything the symbolize stage found."""

    config: SymbolizeConfig
    graph: SymbolicGraph
    frame_labels: dict[str, np.ndarray]  # episode -> (T, K) int16 state indices, -1 = not visible
    labeler: Labeler
    curves: dict[str, Curves]
    clusters: dict[str, ObjectClusters]
    timings: dict[str, float] = field(default_factory=dict)
    #: finger widths at which the hand was taken to hold something (see :func:`symbolize.stable.hold_band`)
    hold_band: tuple[float, float] | None = None
    #: per object with parts, the grid cells where it changes in place (see :mod:`symbolize.parts`)
    parts: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def objects(self) -> list[str]:
        return list(self.config.objects)


def check_inputs(play: PlayData, cfg: SymbolizeConfig) -> TrackSource:
    """Fail fast, in one line, on inputs the stage cannot use (before any work is done)."""
    if not cfg.objects:
        raise SymbolizeError("no objects given; name the task objects, e.g. --objects bowl,pan,stove")
    cfg.check()
    get_extractor(cfg.features)
    play.check(segmentation=track_source(cfg.tracks).needs_segmentation)
    tracks = make_tracks(cfg.tracks, play, list(cfg.objects))  # names, duplicates, what it reads
    need = cfg.smoothing_window()
    for ep in play.episodes:
        T = play.num_samples(ep)
        if T < need:
            raise SymbolizeError(f"{play.path}: {ep} has {T} frames, fewer than the smoothing window "
                                 f"({need} frames for sigma={cfg.sigma}); drop it or lower --sigma")
    return tracks


def _groups(views: list[RestViews], objects: list[str]) -> dict[str, np.ndarray]:
    """Per object, a group id for every keyframe (in keyframe order): consecutive keyframes of an
    episode that the images show in the same state share one."""
    out: dict[str, list[int]] = {o: [] for o in objects}
    for v in views:
        for o in objects:
            if not len(v.frames[o]):
                continue
            ids = [len(out[o])]  # a new group at an episode's first keyframe and after every change
            for same in v.same[o]:
                ids.append(ids[-1] if same else ids[-1] + 1)
            out[o] += ids
    return {o: np.array(ids, np.int64) for o, ids in out.items()}


def symbolize(play: PlayData, cfg: SymbolizeConfig, cache_dir: str | Path | None = None,
              progress: Progress | None = None, executor=None) -> Symbols:
    """Stable states, object states and the transition graph of ``play``.

    Reads images, segmentation and proprioception only, never the dataset's ``gt/`` group.
    ``cache_dir`` keeps per-episode features between runs; ``progress(stage, done, total)``
    reports on the feature extraction (stage "features" or "features (cached)"), then on the rest
    views (stage "rest views"), one call per episode. ``executor`` (an :class:`executor.Executor`;
    None: ``cfg.workers`` local processes) runs the feature extraction; the symbols do not depend
    on it.
    """
    tracks = check_inputs(play, cfg)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    n_ep = len(play.episodes)
    done = [0]

    def tick(ep: str, cached: bool) -> None:
        done[0] += 1
        if progress:
            progress("features (cached)" if cached else "features", done[0], n_ep)

    raw = extract_all(play, list(cfg.objects), cfg.features, Path(cache_dir) if cache_dir else None,
                      cfg.workers, tick, tracks=cfg.tracks, executor=executor)
    timings["features_s"] = time.perf_counter() - t0
    frames = sum(play.num_samples(ep) for ep in play.episodes)
    timings["frames"] = frames

    t1 = time.perf_counter()
    extractor = get_extractor(cfg.features)
    normalizers: dict[str, BlockNormalizer] = {}
    for o in cfg.objects:
        X = np.concatenate([raw[ep][o] for ep in play.episodes])
        if np.isnan(X).any(1).all():
            raise SymbolizeError(f"object {o!r} is absent from every frame of {play.path}")
        normalizers[o] = BlockNormalizer.fit(X, extractor.blocks())
    feats = {ep: {o: normalizers[o](raw[ep][o]) for o in cfg.objects} for ep in play.episodes}

    curves: dict[str, Curves] = {}
    keyframes: list[tuple[str, int]] = []
    proprio = {ep: play.proprio(ep) for ep in play.episodes} if cfg.robot_weight > 0 else {}
    hold = None
    if cfg.hold_rule and proprio and all("gripper_qpos" in p for p in proprio.values()):
        # the fingers' fully closed and fully open widths are the whole dataset's
        hold = hold_band(np.concatenate([finger_width(p["gripper_qpos"]) for p in proprio.values()]),
                         cfg.hold_low, cfg.hold_high)
    for ep in play.episodes:
        c = similarity_curves(feats[ep], proprio.get(ep), cfg, hold)
        # a keyframe must show every object
        visible = np.all([~np.isnan(feats[ep][o][c.keyframes]).any(1) for o in cfg.objects], axis=0)
        c.keyframes = c.keyframes[visible]
        curves[ep] = c
        keyframes += [(ep, int(t)) for t in c.keyframes]
    if not keyframes:
        raise SymbolizeError("no stable states found in any episode; try a lower --min-prominence")
    timings["stable_states_s"] = time.perf_counter() - t1

    t2 = time.perf_counter()
    # each object's state at a keyframe is read from its least occluded view in that state
    views: dict[str, RestViews] = {}
    for i, ep in enumerate(play.episodes):
        views[ep] = rest_views(play, tracks, ep, curves[ep].keyframes, cfg, links=cfg.link_states)
        if progress and (cfg.rest_window > 0 or cfg.link_states):
            progress("rest views", i + 1, n_ep)
    parts: dict[str, np.ndarray] = {}
    if cfg.link_states and cfg.state_parts:  # the parts that tell a state are the whole dataset's
        parts = find_parts(list(views.values()), list(cfg.objects))
        unlink_unseen(list(views.values()), parts)
    parts = {o: cells for o, cells in parts.items() if cells.any()}

    def keep(ep: str, kept: np.ndarray) -> None:
        views[ep] = views[ep].keeping(kept)
        curves[ep].keyframes = curves[ep].keyframes[kept]

    described: dict[str, dict[str, np.ndarray]] = {}  # per episode and object with parts, its views' parts
    for ep in play.episodes:
        if cfg.merge_repeats:  # one keyframe per stable state: its first, or its stillest
            still = curves[ep].smooth[curves[ep].keyframes] if cfg.repeat_keyframe == "stillest" else None
            kept, views[ep] = views[ep].without_repeats(still)
            curves[ep].keyframes = curves[ep].keyframes[kept]
        if cfg.min_view_px > 1 and views[ep].visible_px is not None:  # every object in sight in its view
            keep(ep, np.all([views[ep].visible_px[o] >= cfg.min_view_px for o in cfg.objects], axis=0))
        described[ep] = {o: part_descriptors(*read_views(play, tracks, ep, views[ep].frames[o], o), cells)
                         for o, cells in parts.items()}
        if parts:  # a view that shows none of an object's parts cannot tell its state
            kept = shows_parts(described[ep], len(curves[ep].keyframes))
            keep(ep, kept)
            described[ep] = {o: P[kept] for o, P in described[ep].items()}
    keyframes = [(ep, int(t)) for ep in play.episodes for t in curves[ep].keyframes]
    if not keyframes:
        raise SymbolizeError(f"no keyframe's view shows every object by {cfg.min_view_px} pixels"
                             + (" and some of its parts" if parts else "") + "; try a lower --min-view-px"
                             + (" or --no-state-parts" if parts else ""))
    groups = _groups(list(views.values()), list(cfg.objects)) if cfg.link_states else {}
    timings["rest_views_s"] = time.perf_counter() - t2
    clusters: dict[str, ObjectClusters] = {}
    train = {}
    at_t = np.array([t for _, t in keyframes])
    for o in cfg.objects:
        frames_o = np.concatenate([views[ep].frames[o] for ep in play.episodes])
        X = np.concatenate([feats[ep][o][views[ep].frames[o]] for ep in play.episodes])
        P = None
        if o in parts:  # what its parts show, beside its features
            P = np.concatenate([described[ep][o] for ep in play.episodes])
        clusters[o] = cluster_object(X, cfg, groups.get(o), P)
        clusters[o].views = frames_o
        y = clusters[o].labels
        # the KNN also learns the keyframes' own views where another frame was clustered, to label
        # occluded frames
        moved = np.nonzero(frames_o != at_t)[0]
        at = np.stack([feats[ep][o][t] for ep, t in (keyframes[i] for i in moved)]) if len(moved) else X[:0]
        train[o] = (np.concatenate([X, at]), np.concatenate([y, y[moved]]))
    states = {o: clusters[o].states for o in cfg.objects}
    labeler = Labeler(list(cfg.objects), states, cfg.features, normalizers, train, cfg.knn_k)
    frame_labels: dict[str, np.ndarray] = {}
    for ep in play.episodes:
        frame_labels[ep] = labeler.predict_normalized(feats[ep])
    for i, (ep, t) in enumerate(keyframes):  # keyframes keep their cluster labels
        frame_labels[ep][t] = [clusters[o].labels[i] for o in cfg.objects]
    objects = {o: ObjectInfo(states[o], clusters[o].silhouette) for o in cfg.objects}
    graph = build_graph(objects, [(ep, t, {o: states[o][clusters[o].labels[i]] for o in cfg.objects})
                                  for i, (ep, t) in enumerate(keyframes)])
    timings["states_graph_s"] = time.perf_counter() - t2
    timings["total_s"] = time.perf_counter() - t0
    return Symbols(cfg, graph, frame_labels, labeler, curves, clusters, timings, hold, parts)
