"""Tracks from the dataset's instance segmentation: the stand-in for detection and tracking."""

from __future__ import annotations

import numpy as np

from sim.layout import robot_ids
from sim.names import BadNameError, check_name, short
from sim.playdata import PlayData
from symbolize.tracks import SymbolizeError


class SegmentationTracks:
    """Tracks read from ``obs/agentview_segmentation`` and ``data.attrs["segmentation_ids"]``;
    the robot's instances (:func:`sim.layout.robot_ids`) are kept out of the objects' surroundings.
    """

    def __init__(self, play: PlayData, objects: list[str]):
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
        self.robot_ids = robot_ids(ids, objects)

    needs_segmentation = True

    def masks(self, episode: str, frames: slice, images: np.ndarray | None = None):
        seg = self.play.segmentation(episode, frames)
        robot = np.isin(seg, self.robot_ids) if self.robot_ids else None
        return {o: seg == i for o, i in self.ids.items()}, robot
