"""Object tracks: which pixels of each frame belong to each task object.

The paper detects objects with Qwen and tracks them with SAM2; here the dataset's instance
segmentation stands in for both.  A real tracker plugs in by implementing :class:`TrackSource`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from sim.names import BadNameError, check_name, short
from sim.playdata import PlayData


class SymbolizeError(ValueError):
    """Bad input to the symbolizer; the message names the problem in one line."""


class TrackSource(Protocol):
    """Gives per-frame masks of named objects."""

    objects: list[str]

    def masks(self, episode: str) -> dict[str, np.ndarray]:
        """``{object: (T, H, W) bool}`` for every frame of ``episode``."""

    def robot_mask(self, episode: str) -> np.ndarray | None:
        """``(T, H, W) bool`` of the robot (to keep it out of the objects' context), if known."""


class SegmentationTracks:
    """Tracks read from ``obs/agentview_segmentation`` and ``data.attrs["segmentation_ids"]``.

    ``robot`` names the instance(s) that are the robot itself; they are excluded from the
    objects' surroundings.
    """

    def __init__(self, play: PlayData, objects: list[str], robot: tuple[str, ...] = ("gripper", "robot")):
        if not objects:
            raise SymbolizeError("no objects given; name the task objects, e.g. --objects bowl,pan,stove")
        for o in objects:
            try:
                check_name(o)
            except BadNameError as e:
                raise SymbolizeError(str(e)) from None
        ids = play.segmentation_ids
        unknown = [o for o in objects if o not in ids]
        if unknown:
            known = ", ".join(short(k, 40) if not k.isidentifier() else k for k in sorted(ids)[:20])
            raise SymbolizeError(f"unknown object {short(unknown[0])}; the dataset knows {known}"
                                 + (f" and {len(ids) - 20} more" if len(ids) > 20 else ""))
        if len(set(objects)) != len(objects):
            raise SymbolizeError(f"an object is named twice in {','.join(objects)}")
        for ep in play.episodes:
            if not play.has(ep, play.segmentation_key):
                raise SymbolizeError(f"{play.path}: {ep} has no '{play.segmentation_key}' dataset")
        self.play = play
        self.objects = list(objects)
        self.ids = {o: ids[o] for o in objects}
        self.robot_ids = [ids[r] for r in robot if r in ids and r not in objects]

    def segmentation(self, episode: str) -> np.ndarray:
        return self.play.segmentation(episode)

    def masks(self, episode: str, seg: np.ndarray | None = None) -> dict[str, np.ndarray]:
        seg = self.segmentation(episode) if seg is None else seg
        return {o: seg == i for o, i in self.ids.items()}

    def robot_mask(self, episode: str, seg: np.ndarray | None = None) -> np.ndarray | None:
        if not self.robot_ids:
            return None
        seg = self.segmentation(episode) if seg is None else seg
        return np.isin(seg, self.robot_ids)
