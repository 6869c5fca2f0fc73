"""Frames for the learned modules: every dataset image, downsampled once and kept in memory.

The networks see ``size`` x ``size`` RGB (48 by default): at that size a small CNN trains at
thousands of images per second on two CPU cores, and the scene still reads (the stove's glow,
where the bowl and pan are).  The downsampled frames are cached in the run directory.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable

import cv2
import numpy as np

from sim.layout import robot_ids
from sim.playdata import PlayData
from symbolize.graph import SymbolicGraph


def downsample(images: np.ndarray, size: int) -> np.ndarray:
    """``(N, H, W, 3)`` or ``(H, W, 3)`` uint8 -> ``size`` x ``size`` with area averaging."""
    if images.ndim == 3:
        return cv2.resize(images, (size, size), interpolation=cv2.INTER_AREA)
    return np.stack([cv2.resize(im, (size, size), interpolation=cv2.INTER_AREA) for im in images])


def remove_robot(rgb: np.ndarray, seg: np.ndarray, robot_ids: list[int]) -> np.ndarray:
    """The scene without the robot: its pixels (from the segmentation) inpainted from around them.

    Used for the policy's goal images, so that a goal says where the objects should be and not
    where the gripper happened to be when the frame was recorded."""
    mask = np.isin(seg, robot_ids).astype(np.uint8)
    if not mask.any():
        return rgb
    mask = cv2.dilate(mask, np.ones((3, 3), np.uint8))  # anti-aliased edges belong to the robot too
    return cv2.inpaint(np.ascontiguousarray(rgb), mask, 3, cv2.INPAINT_TELEA)


def write_whole(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """``write(file)`` into ``path``, whole or not at all: into a temporary file beside it, renamed
    into place, so that a failure (a full disk, an interruption) leaves neither a half-written
    cache entry nor the temporary file. The caches of the grounding's arrays are written this way."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@dataclass
class FrameStore:
    """All frames of a dataset: ``images[offsets[e] + t]`` is frame t of episode e."""

    episodes: list[str]
    offsets: np.ndarray  # (E + 1,) start index of each episode, then the total
    images: np.ndarray  # (N, S, S, 3) uint8
    size: int

    def index(self, episode: str, t: int) -> int:
        e = self.episodes.index(episode)
        n = self.offsets[e + 1] - self.offsets[e]
        if not 0 <= t < n:
            raise ValueError(f"{episode} has frames 0..{n - 1}, not {t}")
        return int(self.offsets[e] + t)

    def locate(self, i: int) -> tuple[str, int]:
        e = int(np.searchsorted(self.offsets, i, side="right") - 1)
        return self.episodes[e], int(i - self.offsets[e])

    def episode_of(self) -> np.ndarray:
        """(N,) episode index of every frame."""
        return np.repeat(np.arange(len(self.episodes)), np.diff(self.offsets))

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    @classmethod
    def load(cls, play: PlayData, size: int, cache_dir: Path | None = None, progress=None,
             robot_ids: list[int] | None = None, executor=None) -> "FrameStore":
        """Every frame at ``size`` x ``size`` (cached in ``cache_dir``); with ``robot_ids``, the
        robot is painted out of every frame first (see ``remove_robot``).

        ``executor`` (an :class:`executor.Executor`): the episodes are read, painted and
        downsampled in its workers, each by its path; the images are the same as in one process."""
        episodes = list(play.episodes)
        lengths = [play.num_samples(ep) for ep in episodes]
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        spec = {"path": str(Path(play.path).resolve()), "size": size,
                "mtime": os.stat(play.path).st_mtime_ns, "n": int(offsets[-1])}
        ids = sorted(int(i) for i in robot_ids) if robot_ids else []
        if ids:
            spec["robot_removed"] = ids
        key = hashlib.sha1(json.dumps(spec).encode())
        kind = "scenes" if ids else "frames"
        cache = Path(cache_dir) / f"{kind}_{size}_{key.hexdigest()[:12]}.npy" if cache_dir else None
        if cache is not None and cache.exists():
            images = np.load(cache, mmap_mode="r")
            return cls(episodes, offsets, np.ascontiguousarray(images), size)
        images = np.empty((int(offsets[-1]), size, size, 3), np.uint8)
        jobs = [(str(play.path), play.image_key, play.segmentation_key, ep, size, ids) for ep in episodes]
        if executor is None or executor.runs_here(len(jobs)):
            results = (episode_images(job, play) for job in jobs)  # the file already open
        else:
            results = executor.map(episode_images, jobs)
        for k, chunk in enumerate(results):
            images[offsets[k]: offsets[k + 1]] = chunk
            if progress:
                progress(k + 1, len(episodes))
        if cache is not None:
            write_whole(cache, lambda f: np.save(f, images))
        return cls(episodes, offsets, images, size)


def episode_images(job: tuple, play: PlayData | None = None) -> np.ndarray:
    """One episode's frames at ``size`` x ``size``, the robot painted out when ``robot_ids`` are
    given: the unit of :meth:`FrameStore.load`, ``job = (play_path, image_key, segmentation_key,
    episode, size, robot_ids)``; ``play``: that file already open (else it is opened here)."""
    path, image_key, seg_key, ep, size, ids = job
    if play is None:
        with PlayData(path, image_key, seg_key) as opened:
            return episode_images(job, opened)
    T = play.num_samples(ep)
    out = np.empty((T, size, size, 3), np.uint8)
    for s in range(0, T, 256):
        chunk = play.images(ep, slice(s, s + 256))
        if ids:
            seg = play.segmentation(ep, slice(s, s + 256))
            chunk = np.stack([remove_robot(im, m, ids) for im, m in zip(chunk, seg)])
        out[s: s + len(chunk)] = downsample(chunk, size)
    return out


def node_targets(store: FrameStore, graph: SymbolicGraph, rest_window: int = 3) -> np.ndarray:
    """Target of the next-symbolic-state predictor for every frame (-1: none).

    Between consecutive keyframes of an episode, frames within ``rest_window`` of a keyframe are
    at rest in its node; the frames in between are an observed transition, labeled with the node
    it leads to (z_after).  Frames before the first and after the last keyframe keep that node.
    """
    node_index = {n.id: i for i, n in enumerate(graph.nodes)}
    out = np.full(int(store.offsets[-1]), -1, np.int64)
    by_ep: dict[str, list[tuple[int, int]]] = {}
    for k in graph.keyframes:
        by_ep.setdefault(k.episode, []).append((k.t, node_index[k.node]))
    for e, ep in enumerate(store.episodes):
        kfs = sorted(by_ep.get(ep, []))
        if not kfs:
            continue
        base, T = int(store.offsets[e]), int(store.lengths[e])
        lab = np.full(T, -1, np.int64)
        lab[: kfs[0][0] + 1] = kfs[0][1]
        for (t0, a), (t1, b) in zip(kfs, kfs[1:]):
            lab[t0:t1 + 1] = b
            lab[t0:min(t1, t0 + rest_window + 1)] = a
            lab[max(t0, t1 - rest_window):t1 + 1] = b
        lab[kfs[-1][0]:] = kfs[-1][1]
        out[base:base + T] = lab
    return out


def split_episodes(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic train / held-out split of episode indices."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(n)
    n_val = max(1, int(round(n * val_fraction))) if n > 1 else 0
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def keyframe_occlusion(play: PlayData, graph: SymbolicGraph) -> dict:
    """For every keyframe, the largest fraction of an object's bounding box covered by the robot.

    A subgoal image is best taken with nothing in front of the objects: the policy must see the
    state it is asked to reach, and such frames are also the ones the labeler gets right."""
    ids = play.segmentation_ids
    obj_ids = [ids[o] for o in graph.objects if o in ids]
    robot = robot_ids(ids)
    out = {}
    for k in graph.keyframes:
        seg = play.segmentation(k.episode, slice(k.t, k.t + 1))[0]
        rob = np.isin(seg, robot)
        worst = 0.0
        for i in obj_ids:
            ys, xs = np.nonzero(seg == i)
            if len(ys) == 0:
                worst = 1.0
                continue
            box = rob[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
            worst = max(worst, float(box.mean()))
        out[(k.episode, k.t)] = worst
    return out


def code_bytes(path: str | Path) -> bytes:
    """What of a source file its cache keys follow: a Python file's syntax tree without its
    docstrings (comments and layout are not in it), so that an edited comment or docstring does not
    orphan hours of trainings; any other file's bytes."""
    p = Path(path)
    raw = p.read_bytes()
    if p.suffix != ".py":
        return raw
    try:
        tree = ast.parse(raw)
    except SyntaxError:
        return raw
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree).encode()
