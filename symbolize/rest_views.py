"""Rest views: for every keyframe and object, the least occluded frame that shows the object in the
same state, so that an object's state is described by the object and not by where the hand is.

A keyframe is a moment of stillness, and the robot is often still *at* an object: fingers around
the pan's handle before lifting it, the hand resting over the bowl it just put down.  The object's
features at that frame then describe the occluded object (half a pan), and with few episodes those
frames are numerous enough for the clustering to call them a state of their own.  Objects at rest
do not move, so the frames around a keyframe show the same object from the same camera; the one
with the most of the object visible is a view of the same state without the hand in front.

Two frames t and u show an object in the same state when, on the pixels that neither the robot
nor another tracked object covers in either frame,

* its masks agree (IoU >= ``rest_iou``): it has not been moved, and
* its colors agree (at most ``rest_change`` of its commonly visible pixels differ by more than
  :data:`CHANGED` levels): it has not changed its look (a burner that lights up).

The search walks away from the keyframe on either side for at most ``rest_window`` frames and
stops at the first frame where any tracked object is in another state than at the keyframe (so
that the views differ by the robot only, not by a pan carried past the stove); frames where too
little of an object is visible to tell are stepped over, never chosen for it.

The same test between the rest views of consecutive keyframes links keyframes that show an object
in one state although it looks different (a stove with and without the pan standing on it: the
pan's pixels are left out of the comparison); :func:`symbolize.states.cluster_object` keeps linked
keyframes together.  A keyframe linked to the one before in every object, with no frame in between
showing a change, is the same stable state seen again (:attr:`RestViews.repeat`).  It reads images
and masks only.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from symbolize.config import SymbolizeConfig
from symbolize.parts import CHANGED, link_evidence
from symbolize.tracks import TrackSource

CHUNK = 128  # frames read at once between two keyframes
MARGIN = 6  # pixels around the keyframe's mask compared (a moved object leaves this window)


@dataclass
class RestViews:
    """What the images say about one episode's keyframes, per object."""

    #: (n,) the frame whose view of the object stands for each keyframe
    frames: dict[str, np.ndarray]
    #: (n - 1,) whether the object is seen in the same state at consecutive keyframes: unmoved
    #: and unchanged on their views.  A pan put onto the stove leaves the stove in its state,
    #: though it looks different; a state change, or too little seen to tell, is False.
    same: dict[str, np.ndarray]

    #: (n,) keyframes that are their stable state seen again: every object linked to the keyframe
    #: before, and no frame in between showing one in another state (a pause after a missed
    #: grasp, a second peak in one pause); a missed pause in between (a stove turned on and off
    #: again) shows the change, so the keyframe after it is kept
    repeat: np.ndarray
    #: per object, for every consecutive pair (n - 1), what the comparison saw of the object's parts
    #: (:func:`symbolize.parts.link_evidence`); None where it was not seen in both views
    evidence: dict | None = None
    #: per object, (n,) pixels of it that each view shows
    visible_px: dict | None = None

    def without_repeats(self, stillness: np.ndarray | None = None) -> tuple[np.ndarray, "RestViews"]:
        """``(kept, views)``: one keyframe per stable state.  A keyframe and the :attr:`repeat` s
        after it are one stable state; the one kept is the first, or with ``stillness`` (n,) (the
        smoothed S_t at each keyframe) the stillest, the first of equals.  The link into a kept
        keyframe is the one into its stable state from the state before."""
        n = len(self.repeat)
        starts = np.nonzero(~self.repeat)[0]
        ends = np.r_[starts[1:], n]
        score = np.zeros(n) if stillness is None else np.asarray(stillness, np.float64)
        idx = np.array([a + int(np.argmax(score[a:b])) for a, b in zip(starts, ends)], np.int64)
        kept = np.zeros(n, bool)
        kept[idx] = True
        return kept, self._at(idx, {o: s[starts[1:] - 1] for o, s in self.same.items()}, np.zeros(len(idx), bool))

    def keeping(self, keep: np.ndarray) -> "RestViews":
        """The views of the keyframes ``keep`` marks; the link between two kept keyframes holds
        where every link between them held."""
        idx = np.nonzero(keep)[0]
        same = {o: np.array([bool(s[a:b].all()) for a, b in zip(idx[:-1], idx[1:])], bool) for o, s in self.same.items()}
        return self._at(idx, same, self.repeat[idx])

    def _at(self, idx: np.ndarray, same: dict, repeat: np.ndarray) -> "RestViews":
        """The views of keyframes ``idx`` with the links ``same`` between them (their parts'
        evidence, needed only before, is left out)."""
        px = None if self.visible_px is None else {o: a[idx] for o, a in self.visible_px.items()}
        return RestViews({o: f[idx] for o, f in self.frames.items()}, same, repeat, visible_px=px)


def read_views(play, tracks: TrackSource, episode: str, frames: np.ndarray, obj: str):
    """``(images, masks, covered)`` of ``obj`` at ``frames`` of ``episode``: the images, its masks
    and what may hide it there (the robot, the other tracked objects)."""
    images, masks, covered = [], [], []
    for t in np.asarray(frames, np.int64):
        img = play.images(episode, slice(int(t), int(t) + 1))
        m, robot = tracks.masks(episode, slice(int(t), int(t) + 1), img)
        images.append(img[0])
        masks.append(m[obj][0])
        covered.append(_covered(m, robot)[obj][0])
    return np.array(images), np.array(masks), np.array(covered)


def rest_views(play, tracks: TrackSource, episode: str, keyframes: np.ndarray, cfg: SymbolizeConfig,
               links: bool = True) -> RestViews:
    """The rest views of ``episode``'s ``keyframes`` (the keyframes themselves where no better view
    is found or ``rest_window`` is 0) and, with ``links``, which consecutive keyframes show each
    object in one state.  Reads each needed frame once."""
    objects = list(tracks.objects)
    keyframes = np.asarray(keyframes, np.int64)
    n = len(keyframes)
    frames = {o: keyframes.copy() for o in objects}
    same = {o: np.zeros(max(n - 1, 0), bool) for o in objects}
    evidence = {o: [None] * max(n - 1, 0) for o in objects}
    W = int(cfg.rest_window)
    if not n or (W <= 0 and not links):
        return RestViews(frames, same, np.zeros(n, bool))
    seen: dict[tuple[int, str], tuple] = {}  # (keyframe, object) -> its view's image, mask, covered
    for lo, hi in _spans(keyframes, W, play.num_samples(episode)):
        images = play.images(episode, slice(lo, hi))
        masks, robot = tracks.masks(episode, slice(lo, hi), images)
        covered = _covered(masks, robot)
        areas = {o: masks[o].sum((1, 2)) for o in objects}
        for i, t in enumerate(keyframes):
            if not lo <= t < hi:
                continue
            best = _least_occluded(images, masks, covered, areas, int(t) - lo, W, cfg)
            for o in objects:
                u = best[o]
                frames[o][i] = lo + u
                seen[i, o] = (images[u], masks[o][u], covered[o][u])
    if links:
        for o in objects:
            for i in range(n - 1):
                img0, m0, c0 = seen[i, o]
                img1, m1, c1 = seen[i + 1, o]
                if m0.any() and m1.any():
                    win = _window(m0)
                    same[o][i] = bool(_same_state(m0[win], c0[win], img0[win], m1[win],
                                                  c1[win], img1[win], int(m0.sum()), cfg))
                    if cfg.state_parts:
                        evidence[o][i] = link_evidence(m0, c0, img0, m1, c1, img1, cfg)
    repeat = np.zeros(n, bool)
    for i in range(n - 1):
        if links and all(same[o][i] for o in objects):
            repeat[i + 1] = _unchanged_between(play, tracks, episode, int(keyframes[i]), int(keyframes[i + 1]),
                                               {o: seen[i, o] for o in objects}, cfg)
    px = {o: np.array([int(seen[i, o][1].sum()) if (i, o) in seen else 0 for i in range(n)]) for o in objects}
    return RestViews(frames, same, repeat, evidence, px)


def _unchanged_between(play, tracks: TrackSource, episode: str, t0: int, t1: int, seen: dict, cfg) -> bool:
    """Whether no frame in (t0, t1) shows an object in another state than its view ``seen`` (image,
    mask, covered) of keyframe t0 does; frames where too little of it is visible are stepped over."""
    objects = list(tracks.objects)
    ref = {}
    for o, (img, m, c) in seen.items():
        win = _window(m)
        ref[o] = (win, m[win], c[win], img[win], int(m.sum()))
    for lo in range(t0 + 1, t1, CHUNK):
        sl = slice(lo, min(t1, lo + CHUNK))
        images = play.images(episode, sl)
        masks, robot = tracks.masks(episode, sl, images)
        covered = _covered(masks, robot)
        for o in objects:
            win, m0, c0, img0, area = ref[o]
            for u in range(len(images)):
                if _same_state(m0, c0, img0, masks[o][u][win], covered[o][u][win], images[u][win], area, cfg) is False:
                    return False
    return True


def _covered(masks: dict[str, np.ndarray], robot: np.ndarray | None) -> dict[str, np.ndarray]:
    """Per object, what may hide it: the robot and the other tracked objects."""
    out = {}
    for o, m in masks.items():
        c = np.zeros_like(m) if robot is None else robot.copy()
        for q, other in masks.items():
            if q != o:
                c |= other
        out[o] = c
    return out


def _window(m: np.ndarray) -> tuple[slice, slice]:
    """The part of the image compared: the object's box and :data:`MARGIN` pixels around it."""
    ys, xs = np.nonzero(m)
    H, W = m.shape
    return (slice(max(0, ys.min() - MARGIN), min(H, ys.max() + MARGIN + 1)),
            slice(max(0, xs.min() - MARGIN), min(W, xs.max() + MARGIN + 1)))


def _spans(keyframes: np.ndarray, W: int, T: int) -> list[tuple[int, int]]:
    """Merged frame ranges [lo, hi) covering every keyframe's window."""
    spans: list[list[int]] = []
    for t in sorted(int(v) for v in keyframes):
        lo, hi = max(0, t - W), min(T, t + W + 1)
        if spans and lo <= spans[-1][1]:
            spans[-1][1] = max(spans[-1][1], hi)
        else:
            spans.append([lo, hi])
    return [(a, b) for a, b in spans]


def _least_occluded(images: np.ndarray, masks: dict[str, np.ndarray], covered: dict[str, np.ndarray],
                    areas: dict[str, np.ndarray], t: int, W: int, cfg: SymbolizeConfig) -> dict[str, int]:
    """Per object, the index (into the arrays) of the frame within ``W`` of ``t`` that shows the
    most of it, among the frames where no object is in another state than at ``t``: only the
    robot has moved, so the views differ by what the robot hides."""
    ref = {}
    for o, mask in masks.items():
        m_t = mask[t]
        area = int(m_t.sum())
        if area == 0:
            continue
        win = _window(m_t)
        ref[o] = (win, m_t[win], covered[o][t][win], images[t][win], area)
    best = {o: (t, r[4]) for o, r in ref.items()}
    for step in (-1, 1):
        u = t + step
        while 0 <= u < len(images) and abs(u - t) <= W:
            same = {}
            for o, (win, m0, c0, img0, area) in ref.items():
                same[o] = _same_state(m0, c0, img0, masks[o][u][win], covered[o][u][win], images[u][win], area, cfg)
            if any(v is False for v in same.values()):
                break  # the scene has changed: views beyond show another state
            for o, v in same.items():
                a = int(areas[o][u])
                b, b_area = best[o]
                if v and (a > b_area or (a == b_area and abs(u - t) < abs(b - t))):
                    best[o] = (u, a)
            u += step
    return {o: best[o][0] if o in best else t for o in masks}


def _same_state(m0, c0, img0, m1, c1, img1, area_t: int, cfg: SymbolizeConfig) -> bool | None:
    """Whether the object is in the same state in two frames (None: too little visible to tell)."""
    free = ~(c0 | c1)
    a, b = m0 & free, m1 & free
    union = np.count_nonzero(a | b)
    if union < max(12, 0.25 * area_t):
        return None
    both = a & b
    shared = np.count_nonzero(both)
    if shared < cfg.rest_iou * union:
        return False
    changed = cv2.absdiff(img0, img1).max(-1) > CHANGED
    return bool(np.count_nonzero(changed & both) <= cfg.rest_change * shared)
