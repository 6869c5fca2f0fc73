"""Object tracks: which pixels of each frame belong to each task object.

The paper detects objects with Qwen and tracks them with SAM2; here the dataset's instance
segmentation stands in for both.  A real tracker plugs in by implementing :class:`TrackSource`
and one line in :data:`TRACK_SOURCES`; ``vis2plan symbolize --tracks NAME`` picks it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from sim.names import short

if TYPE_CHECKING:  # light at import: the command line lists TRACK_SOURCES
    import numpy as np

    from sim.playdata import PlayData


class SymbolizeError(ValueError):
    """Bad input to the symbolizer; the message names the problem in one line."""


class TrackSource(Protocol):
    """Gives per-frame masks of named objects, made with ``(play, objects)``."""

    objects: list[str]
    #: whether it reads the dataset's instance segmentation (the dataset must then have it)
    needs_segmentation: bool

    def masks(self, episode: str, frames: slice, images: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
        """``({object: (T, H, W) bool}, robot (T, H, W) bool or None)`` for ``frames`` of
        ``episode``; ``images`` are those frames' RGB images.  The robot mask keeps the robot out
        of the objects' surroundings."""


#: track source name -> its class (``"module:class"`` strings are imported on use)
TRACK_SOURCES = {"segmentation": "symbolize.segmentation_tracks:SegmentationTracks"}


def track_source(name: str) -> type:
    """The class registered as ``name`` in :data:`TRACK_SOURCES`."""
    from sim.lazy import resolve

    if name not in TRACK_SOURCES:
        raise SymbolizeError(f"unknown track source {short(name)}; sources are {', '.join(sorted(TRACK_SOURCES))}")
    return resolve(TRACK_SOURCES[name])


def make_tracks(name: str, play: "PlayData", objects: list[str]) -> TrackSource:
    """The track source registered as ``name``, over ``play``'s ``objects``."""
    return track_source(name)(play, objects)
