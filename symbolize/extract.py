"""Per-episode feature extraction: chunked, cached on disk, optionally in parallel processes."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Callable

import numpy as np

from sim.files import replacing
from sim.playdata import PlayData
from symbolize.features import get_extractor
from symbolize.features.embedded import EmbeddedFeatures, _codes, palette
from symbolize.tracks import TrackSource, make_tracks

CHUNK = 128  # frames processed at once: big arrays spend their time in page faults


def dataset_identity(play: PlayData) -> dict:
    st = os.stat(play.path)
    return {"path": str(Path(play.path).resolve()), "size": st.st_size, "mtime_ns": st.st_mtime_ns}


def cache_key(play: PlayData, objects: list[str], fingerprint: str, tracks: str = "segmentation") -> str:
    ident = {"data": dataset_identity(play), "objects": objects, "features": fingerprint}
    if tracks != "segmentation":  # the keys of caches written before track sources had names stay valid
        ident["tracks"] = tracks
    blob = json.dumps(ident, sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def extract_episode(play: PlayData, tracks: TrackSource, extractor, episode: str) -> dict[str, np.ndarray]:
    """Raw features ``{object: (T, D) float32}`` of one episode (NaN rows: object not visible)."""
    T = play.num_samples(episode)
    parts: dict[str, list[np.ndarray]] = {o: [] for o in tracks.objects}
    for s in range(0, T, CHUNK):
        sl = slice(s, min(T, s + CHUNK))
        images = play.images(episode, sl)
        masks, robot = tracks.masks(episode, sl, images)
        codes = _embedded_codes(extractor, images, masks) if isinstance(extractor, EmbeddedFeatures) else None
        for o in tracks.objects:
            others = [masks[q] for q in tracks.objects if q != o]
            if codes is not None:
                parts[o].append(extractor.extract(images, masks[o], robot, others, codes))
            else:
                parts[o].append(extractor.extract(images, masks[o], robot))
    return {o: np.concatenate(v) for o, v in parts.items()}


def _embedded_codes(extractor: EmbeddedFeatures, images: np.ndarray, masks: dict[str, np.ndarray]) -> np.ndarray:
    """The palette codes the ``embedded`` descriptor reads, shared by all objects: computed only on
    the part of the frames around the objects (zero elsewhere, where no object's features look)."""
    regions = [r for r in (extractor.region(m) for m in masks.values()) if r is not None]
    codes = np.zeros(images.shape[:3], np.int32)
    if regions:
        ys = slice(min(r[0].start for r in regions), max(r[0].stop for r in regions))
        xs = slice(min(r[1].start for r in regions), max(r[1].stop for r in regions))
        codes[:, ys, xs] = _codes(palette(images[:, ys, xs]))
    return codes


# ------------------------------------------------------------------------- worker processes
_W: dict = {}


def _init(path: str, objects: list[str], spec: str, image_key: str, seg_key: str, tracks: str) -> None:
    play = PlayData(path, image_key=image_key, segmentation_key=seg_key)
    _W.update(play=play, tracks=make_tracks(tracks, play, objects), extractor=get_extractor(spec))


def _work(episode: str) -> tuple[str, dict[str, np.ndarray]]:
    return episode, extract_episode(_W["play"], _W["tracks"], _W["extractor"], episode)


def extract_all(play: PlayData, objects: list[str], spec: str, cache_dir: Path | None, workers: int = 1,
                progress: Callable[[str, bool], None] | None = None,
                tracks: str = "segmentation", executor=None) -> dict[str, dict[str, np.ndarray]]:
    """Raw features of every episode, ``{episode: {object: (T, D)}}``, from the cache where it has
    them; ``tracks`` names the track source (:data:`symbolize.tracks.TRACK_SOURCES`). Episodes not
    cached are units of ``executor`` (None: ``workers`` local processes), which read the play file
    by its path."""
    from executor import LocalExecutor

    executor = executor or LocalExecutor(workers)
    extractor = get_extractor(spec)
    source = make_tracks(tracks, play, objects)
    folder = None
    if cache_dir is not None:
        folder = Path(cache_dir) / cache_key(play, objects, extractor.fingerprint(), tracks)
        folder.mkdir(parents=True, exist_ok=True)
    out: dict[str, dict[str, np.ndarray]] = {}
    todo = []
    for ep in play.episodes:
        f = folder / f"{ep}.npz" if folder else None
        if f is not None and f.exists():
            with np.load(f) as z:
                out[ep] = {o: z[o] for o in objects}
            if progress:
                progress(ep, True)
        else:
            todo.append(ep)

    def store(ep: str, feats: dict[str, np.ndarray]) -> None:
        out[ep] = feats
        if folder is not None:
            with replacing(folder / f"{ep}.npz") as tmp:
                np.savez(tmp, **feats)
        if progress:
            progress(ep, False)

    if executor.runs_here(len(todo)):
        for ep in todo:
            store(ep, extract_episode(play, source, extractor, ep))
    else:
        initargs = (str(Path(play.path).resolve()), objects, spec, play.image_key, play.segmentation_key, tracks)
        for ep, feats in executor.map(_work, todo, _init, initargs):
            store(ep, feats)
    return {ep: out[ep] for ep in play.episodes}
