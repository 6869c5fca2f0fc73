"""An object's *parts*: where it changes its look without moving (a stove's knob and burner).

A stove with a pan standing on it shows whether it is on only by its knob, a few pixels of a
128-pixel image; its features at large (colour, surroundings, thumbnail) then say "off" as well
as "on", and a link between two keyframes can compare pixels that show nothing of the state (a
pan held over the knob in one view, standing on the burner in the next).  The dataset itself says
where the state shows: between consecutive keyframes whose views show an object unmoved but
changed in colour, the pixels that changed lie on its parts.

On a :data:`PART_GRID` x :data:`PART_GRID` grid over the object's box,

* :func:`link_evidence` records, for two views, which cells changed and which cells both show;
* :func:`find_parts` keeps the cells that changed in at least ``min_share`` of the dataset's
  colour changes, for objects that change colour in place often enough to have parts at all;
* :func:`unlink_unseen` drops the links whose two views did not both show a quarter of the part
  cells (the comparison could not have seen a change), so that the two keyframes are clustered
  apart;
* :func:`part_descriptors` describes keyframe views by their part cells (how bright the object
  is in each), hidden cells left out: the clustering
  (:func:`symbolize.states.cluster_object`) compares two views on the cells both show;
* :func:`shows_parts` tells the views that show some of every object's parts: a keyframe whose view
  shows none of them cannot tell that object's state and is dropped.

It reads images and masks only.  Objects that never change in place have no parts, and nothing
here changes for them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from symbolize.config import SymbolizeConfig

if TYPE_CHECKING:  # pragma: no cover
    from symbolize.rest_views import RestViews

PART_GRID = 16  # cells per side of the grid over an object's box
CHANGED = 40  # a pixel whose colour moved by more than this (any channel, 0..255) has changed
MIN_SHARE = 0.2  # a part cell changed in at least this share of the object's colour changes
#: an object has parts when this share of the links comparing it saw it change colour in place (LIBERO:
#: the stove 0.15-0.20, the pan 0.01-0.03, the bowl 0-0.01)
MIN_CHANGES = 0.1
#: a link needs this share of the part cells in sight in both views: about the stove's knob alone
#: (its burner under a pan; the knob and burner touch on the grid and make one connected piece)
MIN_SEEN = 0.25
BOX_TOLERANCE = 0.2  # a view's box this much off the object's usual size hides its parts


def _box(m: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(m)
    return int(ys.min()), int(xs.min()), int(ys.max() - ys.min() + 1), int(xs.max() - xs.min() + 1)


def _cell_counts(mask: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """Pixels of ``mask`` per grid cell of ``box`` (y0, x0, h, w)."""
    y0, x0, h, w = box
    yy, xx = np.nonzero(mask[y0:y0 + h, x0:x0 + w])
    grid = np.zeros((PART_GRID, PART_GRID))
    np.add.at(grid, (yy * PART_GRID // h, xx * PART_GRID // w), 1.0)
    return grid


def link_evidence(m0, c0, img0, m1, c1, img1, cfg: SymbolizeConfig):
    """``(colour_changed, changed, shown)`` of one object between two views (masks ``m``, what
    covers it ``c``, images): whether it was unmoved but changed colour, the grid cells (over its
    box in the first view) where its pixels changed, and the cells that neither view has mostly
    covered (by the robot or another object)."""
    free = ~(c0 | c1)
    a, b = m0 & free, m1 & free
    both = a & b
    union = np.count_nonzero(a | b)
    unmoved = union > 0 and np.count_nonzero(both) >= cfg.rest_iou * union
    changed = (cv2.absdiff(img0, img1).max(-1) > CHANGED) & both
    box = _box(m0)
    shown = _cell_counts(free, box) >= 0.5 * _cell_counts(np.ones_like(m0), box)  # mostly uncovered in both
    colour_changed = bool(unmoved and np.count_nonzero(changed) > cfg.rest_change * np.count_nonzero(both))
    return colour_changed, _cell_counts(changed, box) > 0, shown


def find_parts(views: "list[RestViews]", objects: list[str], min_share: float = MIN_SHARE,
               min_changes: float = MIN_CHANGES) -> dict[str, np.ndarray]:
    """Per object, the (PART_GRID, PART_GRID) cells where its pixels changed in at least
    ``min_share`` of its colour changes over all ``views``; none for an object that changed in
    place in fewer than ``min_changes`` of the links that compared it (a pan nudged a few times in
    hundreds of keyframes is no object with parts)."""
    parts = {}
    for o in objects:
        compared = [e for v in views for e in (v.evidence or {}).get(o, []) if e is not None]
        changes = [e[1] for e in compared if e[0]]
        parts[o] = np.zeros((PART_GRID, PART_GRID), bool)
        if changes and len(changes) >= min_changes * len(compared):
            parts[o] = np.mean(changes, axis=0) >= min_share
    return parts


def unlink_unseen(views: "list[RestViews]", parts: dict[str, np.ndarray], min_seen: float = MIN_SEEN) -> int:
    """Drop the links (``same``) whose two views did not both show at least ``min_seen`` of the
    object's part cells (the comparison could not have seen a change): the two keyframes are then
    clustered apart.  ``repeat`` stays: a repeated stable state is known by every frame between
    the two keyframes showing no change (:func:`symbolize.rest_views.rest_views`), not by their two
    views alone.  Changes ``views`` in place; returns how many links went."""
    dropped = 0
    for o, cells in parts.items():
        if not cells.any():
            continue
        for v in views:
            for i, e in enumerate((v.evidence or {}).get(o, [])):
                if e is not None and v.same[o][i] and e[2][cells].mean() < min_seen:
                    v.same[o][i] = False
                    dropped += 1
    return dropped


def part_descriptors(images: np.ndarray, masks: np.ndarray, covered: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(N, cells) descriptors of N views of one object (images (N, H, W, 3), its masks and what
    covers it (N, H, W) bool): per part cell, the object's mean brightness there (0..1: a burner's
    glow, a knob turned); NaN where the cell is mostly covered, and for every cell of a view whose
    box is more than :data:`BOX_TOLERANCE` off the object's median box over the ``N`` views.

    The share of a cell the object fills is no part of it: on a tracked mask, an outline a pixel
    off (a bowl's rim left to the stove under it, the dark pan's pixels given to the dark burner)
    moves it more than the state does."""
    out = np.full((len(images), int(cells.sum())), np.nan)
    if not len(images):  # an episode without keyframes
        return out
    boxes = [_box(m) if m.any() else None for m in masks]
    sizes = np.array([b[2:] for b in boxes if b is not None], float)
    typical = np.median(sizes, 0) if len(sizes) else None
    for i, (img, m, c) in enumerate(zip(images, masks, covered)):
        box = boxes[i]
        # a box much smaller than the object's usual one is the box of what is left in sight (a
        # stove under a pan): its grid would put the cells elsewhere, so its parts count as hidden
        if box is None or np.any(np.abs(np.array(box[2:]) - typical) > BOX_TOLERANCE * typical):
            continue
        y0, x0, h, w = box
        area = _cell_counts(np.ones_like(m), box)
        own = _cell_counts(m, box)
        ys, xs = np.nonzero(m[y0:y0 + h, x0:x0 + w])
        brightness = np.zeros((PART_GRID, PART_GRID))
        grey = img[y0:y0 + h, x0:x0 + w][ys, xs].astype(np.float64).mean(1) / 255.0
        np.add.at(brightness, (ys * PART_GRID // h, xs * PART_GRID // w), grey)
        brightness = np.divide(brightness, own, out=np.zeros_like(brightness), where=own > 0)
        hidden = _cell_counts(c & ~m, box)
        desc = brightness[cells]
        desc[(hidden > 0.5 * area)[cells]] = np.nan  # cells mostly covered
        out[i] = desc
    return out


def shows_parts(described: dict[str, np.ndarray], n: int) -> np.ndarray:
    """(n,) whether each of n views shows some part cell of every object in ``described`` (per
    object, its views' :func:`part_descriptors`)."""
    return np.all([~np.isnan(P).all(1) for P in described.values()], axis=0) if described else np.ones(n, bool)

