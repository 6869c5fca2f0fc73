"""What the policy trains on: play frames aligned with a FrameStore, actions scaled to [-1, 1] by
the world's action bounds, proprioception, object boxes and gripper close-ups; and the helpers
that make the same inputs from a live image."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from grounding.data import FrameStore, write_whole
from sim.layout import robot_ids

#: this module's code, in the cached inputs' names (a changed crop or box rule makes them anew)
_CODE = hashlib.sha1(Path(__file__).read_bytes()).hexdigest()[:12]


def action_high(play) -> np.ndarray:
    """The action bounds of the world ``play`` was recorded in (actions are scaled by them)."""
    from sim.world import world_class, world_name_of

    return np.asarray(world_class(world_name_of(play)).action_high, dtype=float)


# ------------------------------------------------------------------------------ data
def gripper_crop(rgb: np.ndarray, seg: np.ndarray, robot: list[int], window: int, size: int) -> np.ndarray:
    """A ``window`` x ``window`` close-up of the full frame around the robot (the lower half of its
    mask, where the fingers are), at ``size`` x ``size``; the image centre when it is not visible."""
    H, W = seg.shape
    ys, xs = np.nonzero(np.isin(seg, robot))
    if len(ys):
        cy = int(np.percentile(ys, 75))
        cx = int(np.median(xs[ys >= np.percentile(ys, 50)]))
    else:
        cy, cx = H // 2, W // 2
    y0 = int(np.clip(cy - window // 2, 0, H - window))
    x0 = int(np.clip(cx - window // 2, 0, W - window))
    return cv2.resize(rgb[y0:y0 + window, x0:x0 + window], (size, size), interpolation=cv2.INTER_AREA)


def wrist_view(rgb: np.ndarray, size: int) -> np.ndarray:
    """A wrist camera's image at ``size`` x ``size`` (the policy's close-up)."""
    return cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA)


def boxes_from_segmentation(seg: np.ndarray, ids: list[int]) -> np.ndarray:
    """(T, H, W) instance ids -> (T, 4 * objects): per object centre x, y and size w, h in [0, 1]
    (zeros where the object is not visible)."""
    T, H, W = seg.shape
    out = np.zeros((T, 4 * len(ids)), np.float32)
    for k, i in enumerate(ids):
        m = seg == i
        rows, cols = m.any(2), m.any(1)
        vis = rows.any(1)
        y0 = rows.argmax(1)
        y1 = H - rows[:, ::-1].argmax(1)
        x0 = cols.argmax(1)
        x1 = W - cols[:, ::-1].argmax(1)
        out[vis, 4 * k] = (x0 + x1)[vis] / (2 * W)
        out[vis, 4 * k + 1] = (y0 + y1)[vis] / (2 * H)
        out[vis, 4 * k + 2] = (x1 - x0)[vis] / W
        out[vis, 4 * k + 3] = (y1 - y0)[vis] / H
    return out


@dataclass
class PolicyData:
    """Everything the policy trains on, aligned with a FrameStore's frame indices."""

    store: FrameStore  # images at the policy's size
    actions: np.ndarray  # (N, 7) normalized to [-1, 1]
    proprio: np.ndarray  # (N, 9)
    boxes: np.ndarray  # (N, 4 * objects)
    next_keyframe: np.ndarray | None = None  # (N,) frame index of the next keyframe after each frame
    goal_store: FrameStore | None = None  # goal images (the robot painted out); None: ``store``
    crops: np.ndarray | None = None  # (N, crop, crop, 3) close-ups of the gripper
    action_high: np.ndarray | None = None  # (7,) the world's action bounds the actions were scaled by
    #: (N,) the graph node of each frame's next keyframe (-1: none), and each node's keyframes' frame
    #: indices (node index -> sorted array), for goals from other episodes
    next_node: np.ndarray | None = None
    node_frames: list | None = None

    @classmethod
    def load(cls, play, store: FrameStore, objects: list[str], graph=None, progress=None,
             goal_store: FrameStore | None = None, crop: tuple[int, int] | None = None,
             wrist_camera: str = "", cache_dir: Path | None = None) -> "PolicyData":
        """``crop``: (window, size) of the gripper close-ups, None for none; ``wrist_camera``: the
        play stream whose images (at the crop's size) are the close-ups instead. The boxes and the
        close-ups (most of the time it takes) are kept in ``cache_dir`` where given, named by the
        play file and the settings, as the frame store is."""
        ids = [play.segmentation_ids[o] for o in objects]
        robot = robot_ids(play.segmentation_ids)
        acts, props, boxes, crops = [], [], [], []
        high = action_high(play)
        spec = {"path": str(Path(play.path).resolve()), "mtime": os.stat(play.path).st_mtime_ns,
                "n": int(store.offsets[-1]), "ids": [int(i) for i in ids], "robot": sorted(int(i) for i in robot),
                "crop": list(crop) if crop else None, "wrist": wrist_camera if crop else "", "code": _CODE}
        key = hashlib.sha1(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:12]
        path = Path(cache_dir) / f"policy-inputs_{key}.npz" if cache_dir else None
        cached = None
        if path is not None and path.exists():
            with np.load(path) as z:
                cached = {k: z[k] for k in z.files}
        for k, ep in enumerate(play.episodes):
            acts.append(play.actions(ep) / high)
            p = play.proprio(ep)
            props.append(np.concatenate([p["eef_pos"], p["eef_quat"], p["gripper_qpos"]], 1))
            T = play.num_samples(ep)
            for s in range(0, T, 256) if cached is None else ():
                seg = play.segmentation(ep, slice(s, s + 256))
                boxes.append(boxes_from_segmentation(seg, ids))
                if crop and wrist_camera:
                    crops.append(np.stack([wrist_view(im, crop[1])
                                           for im in play.stream(ep, wrist_camera, slice(s, s + 256))]))
                elif crop:
                    rgb = play.images(ep, slice(s, s + 256))
                    crops.append(np.stack([gripper_crop(im, m, robot, *crop) for im, m in zip(rgb, seg)]))
            if progress:
                progress(k + 1, len(play.episodes))
        if cached is not None:
            boxes, crops = [cached["boxes"]], [cached["crops"]] if "crops" in cached else []
        elif path is not None:
            arrays = {"boxes": np.concatenate(boxes), **({"crops": np.concatenate(crops)} if crops else {})}
            write_whole(path, lambda f: np.savez(f, **arrays))
        nxt = next_node = node_frames = None
        if graph is not None:
            nxt = np.repeat(store.offsets[1:] - 1, np.diff(store.offsets))  # default: the episode's end
            next_node = np.full(len(nxt), -1, np.int64)
            index = {n.id: i for i, n in enumerate(graph.nodes)}
            frames: list[list[int]] = [[] for _ in graph.nodes]
            by_ep: dict[str, list[tuple[int, int]]] = {}
            for k in graph.keyframes:
                by_ep.setdefault(k.episode, []).append((k.t, index[k.node]))
            for e, ep in enumerate(store.episodes):
                base = int(store.offsets[e])
                prev = 0
                for t, node in sorted(by_ep.get(ep, [])):
                    nxt[base + prev: base + t] = base + t  # frames before keyframe t aim at it
                    next_node[base + prev: base + t] = node
                    frames[node].append(base + t)
                    prev = t
            node_frames = [np.asarray(sorted(f), np.int64) for f in frames]
        return cls(store, np.concatenate(acts).astype(np.float32), np.concatenate(props).astype(np.float32),
                   np.concatenate(boxes), nxt, goal_store, np.concatenate(crops) if crops else None, high,
                   next_node, node_frames)
