"""``embedded``: a fast, offline object-centric descriptor built with OpenCV and numpy.

Per object and frame it describes

* ``geometry``: where the object is and how big (centre and size of its bounding box, sqrt of
  the area of its convex hull): what the object rests on largely decides where it is;
* ``color``: a 16-bin palette histogram of the object's own pixels (a glowing burner is part of
  the stove);
* ``context``: the same histogram over a ring of pixels around the mask: the surface the object
  rests on and its neighbours;
* ``thumb``: an 8x8 color thumbnail of a square crop around the object, 1.5x its size, which
  changes as soon as a hand comes near.

The robot is never part of an object's surroundings, and neither is an object's *load*: another
tracked object lying mostly inside this object's convex hull (a pan on the stove).  Without that
rule the stove's appearance would say what stands on it, not whether it is on.  In the thumbnail,
robot and load pixels are painted over with the object's own mean color (inside its hull) or its
surroundings' mean color (outside), so that a gripper hovering in front of an object at rest does
not make it look like another state.

``embedded:support-only`` (``EmbeddedFeatures(loads_only=False)``) goes further: every other
tracked object is left out but the one this object rests on (its *support*: this object lies
mostly within the other's box, the stove under a pan), a neighbour beside it too.  In LIBERO the
pan resting on the table beside the stove split the stove's "off" in two with the load rule alone;
the other objects' places are their own symbols.  It is not the default until the kitchen's sweep
has been measured again with it.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from symbolize.features.base import Block, bboxes

N_BINS = 16
_SOURCE_HASH = hashlib.sha1(Path(__file__).read_bytes()).hexdigest()[:10]


# Palette: 4 gray levels (by value) for unsaturated colors, then 6 hues x 2 brightness levels for
# saturated ones.  Computed as HSV -> per-channel lookup -> sum -> final lookup, all in OpenCV on
# uint8 (numpy temporaries made this the slowest step of feature extraction).
_V_EDGES = (50, 64, 128, 190, 192)  # value classes: <50, <64, <128, <190, <192, rest


def _channel_luts() -> np.ndarray:
    x = np.arange(256)
    hue = np.minimum(x // 30, 5) * 12  # hue bin, spaced by 12
    sat = (x >= 90).astype(int) * 6  # saturated flag, spaced by 6
    vcls = np.searchsorted(_V_EDGES, x, side="right")  # 0..5
    return np.stack([hue, sat, vcls], 1).astype(np.uint8).reshape(256, 1, 3)


def _final_lut() -> np.ndarray:
    lut = np.zeros(256, np.uint8)
    for h in range(6):
        for sbit in range(2):
            for vc in range(6):
                gray = {0: 0, 1: 0, 2: 1, 3: 2, 4: 2, 5: 3}[vc]
                bright = vc >= 4  # v >= 190
                saturated = sbit == 1 and vc >= 1  # and v >= 50
                lut[h * 12 + sbit * 6 + vc] = 4 + 2 * h + bright if saturated else gray
    return lut


_CH_LUT = _channel_luts()
_FINAL_LUT = _final_lut()


def palette(images: np.ndarray) -> np.ndarray:
    """``(T, H, W) uint8`` palette index (0..15) of every pixel of ``images`` (T, H, W, 3) RGB."""
    T, H, W, _ = images.shape
    hsv = cv2.cvtColor(np.ascontiguousarray(images).reshape(T * H, W, 3), cv2.COLOR_RGB2HSV)
    ch = cv2.LUT(hsv, _CH_LUT)
    code = cv2.add(cv2.add(ch[..., 0], ch[..., 1]), ch[..., 2])
    return cv2.LUT(code, _FINAL_LUT).reshape(T, H, W)


def _codes(pal: np.ndarray) -> np.ndarray:
    """Palette index offset by frame, so that one bincount gives every frame's histogram."""
    T = pal.shape[0]
    return pal.astype(np.int32) + (np.arange(T, dtype=np.int32) * N_BINS)[:, None, None]


def _histograms(codes: np.ndarray, region: np.ndarray) -> np.ndarray:
    """Normalized palette histograms of ``region`` (T, H, W) bool, per frame."""
    T = codes.shape[0]
    counts = np.bincount(codes[region], minlength=T * N_BINS).reshape(T, N_BINS)
    total = counts.sum(1, keepdims=True)
    return (counts / np.maximum(total, 1)).astype(np.float32)


def _dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    """Dilate every frame at once: frames stacked with a blank band between them."""
    T, H, W = mask.shape
    padded = np.zeros((T, H + 2 * radius, W), np.uint8)
    padded[:, radius:radius + H] = mask
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    out = cv2.dilate(padded.reshape(T * (H + 2 * radius), W), k).reshape(T, H + 2 * radius, W)
    return out[:, radius:radius + H].astype(bool)


@dataclass(frozen=True)
class EmbeddedFeatures:
    """Settings of the ``embedded`` descriptor (block weights, ring width, crop size)."""

    ring: float = 0.05  # ring width around the mask, as a fraction of the image width
    crop_scale: float = 1.5
    thumb: int = 8
    w_geometry: float = 1.0
    w_color: float = 1.0
    w_context: float = 1.0
    w_thumb: float = 1.0
    #: leave out of the surroundings only a load (another object mostly inside the hull; the default
    #: until the kitchen's sweep is measured again), or else every other tracked object but the
    #: object's support (``embedded:support-only``)
    loads_only: bool = True
    name: str = "embedded"

    def fingerprint(self) -> str:
        # the module's own source is part of the key: changing the algorithm invalidates caches
        return f"embedded-{_SOURCE_HASH}:" + ",".join(f"{k}={v}" for k, v in sorted(asdict(self).items()))

    def blocks(self) -> list[Block]:
        g, c, x = 5, N_BINS, N_BINS
        t = self.thumb * self.thumb * 3
        return [Block("geometry", 0, g, self.w_geometry), Block("color", g, g + c, self.w_color),
                Block("context", g + c, g + c + x, self.w_context),
                Block("thumb", g + c + x, g + c + x + t, self.w_thumb)]

    @property
    def dim(self) -> int:
        return self.blocks()[-1].stop

    def extract(self, images: np.ndarray, mask: np.ndarray, robot: np.ndarray | None,
                others: list[np.ndarray] | None = None, codes: np.ndarray | None = None) -> np.ndarray:
        """See :class:`~symbolize.features.base.FeatureExtractor`; ``others`` are the masks of the
        other tracked objects (to find this object's load), ``codes`` the episode's precomputed
        :func:`_codes` of its :func:`palette` (shared by all objects)."""
        T, H, W, _ = images.shape
        out = np.full((T, self.dim), np.nan, np.float32)
        box, visible = bboxes(mask)
        if not visible.any():
            return out
        codes = _codes(palette(images)) if codes is None else codes
        frames = np.nonzero(visible)[0]
        r = self.ring_px(W)
        windows = _crop_windows(box, self.crop_scale)
        # everything below sees only the part of the frames around the object (its boxes, their
        # ring and the thumbnails' crop windows): full-frame arrays made this step slow
        ys, xs = _region(box[frames], r, windows[frames], H, W)
        oy, ox = ys.start, xs.start
        images, mask, codes = images[:, ys, xs], mask[:, ys, xs], codes[:, ys, xs]
        robot = None if robot is None else robot[:, ys, xs]
        local = box - [ox, oy, ox, oy]
        hull = np.zeros_like(mask)
        for t in frames:
            x0, y0, x1, y1 = local[t]
            hull[t, y0:y1, x0:x1] = _convex_hull(mask[t, y0:y1, x0:x1])
        excluded = np.zeros_like(mask) if robot is None else robot.copy()
        own = None if self.loads_only else mask.sum((1, 2))
        for other in others or []:
            if self.loads_only:
                area = other.sum((1, 2))  # the whole object, also where it leaves the region
                other = other[:, ys, xs]
                load = (other & hull).sum((1, 2)) > 0.5 * np.maximum(area, 1)
                excluded[load] |= other[load]
                continue
            # every other object but this one's support (this object mostly within its box: a pan
            # on the stove keeps the stove as its surroundings)
            other = other[:, ys, xs]
            box_o, seen = bboxes(other)
            support = seen & (_pixels_within(mask, own, local, box_o) > 0.5 * np.maximum(own, 1))
            excluded[~support] |= other[~support]
        hull_area = hull.sum((1, 2)).astype(np.float32)
        geometry = np.stack([(box[:, 0] + box[:, 2]) / (2 * W), (box[:, 1] + box[:, 3]) / (2 * H),
                             np.sqrt(hull_area) / W, (box[:, 2] - box[:, 0]) / W, (box[:, 3] - box[:, 1]) / H], 1)
        color = _histograms(codes, mask)
        ring = _dilate(mask, r) & ~mask & ~excluded
        context = _histograms(codes, ring)
        # what is painted over in the thumbnail: robot and load inside the hull, robot outside it
        paint_in = excluded & hull
        paint_out = (robot & ~hull) if robot is not None else np.zeros_like(mask)
        needs = paint_in.any((1, 2)) | paint_out.any((1, 2))
        thumbs = np.zeros((T, self.thumb * self.thumb * 3), np.float32)
        for t in frames:
            a0, b0, side = (int(v) for v in windows[t])
            thumbs[t] = self._thumbnail(images[t], (a0 - ox, b0 - oy, side), mask[t], ring[t],
                                        paint_in[t] if needs[t] else None,
                                        paint_out[t] if needs[t] else None).reshape(-1) / 255.0
        feats = np.concatenate([geometry, color, context, thumbs], 1)
        out[visible] = feats[visible]
        return out

    def ring_px(self, W: int) -> int:
        """Width in pixels of the ring around the mask, for images ``W`` pixels wide."""
        return max(2, int(round(self.ring * W)))

    def region(self, mask: np.ndarray) -> tuple[slice, slice] | None:
        """Rows and columns of the frames that :meth:`extract` reads for an object with ``mask``
        (T, H, W); None where it is never visible."""
        box, visible = bboxes(mask)
        if not visible.any():
            return None
        H, W = mask.shape[1:]
        return _region(box[visible], self.ring_px(W), _crop_windows(box[visible], self.crop_scale), H, W)

    def _thumbnail(self, img, window, mask, ring, paint_in, paint_out) -> np.ndarray:
        """Square crop ``window`` (a0, b0, side: ``crop_scale`` x the object's size, around it), with
        what is not the object painted over (inside its hull with its own mean color, outside with
        its surroundings'), resized to ``thumb`` x ``thumb``; cut out of the small window only, for
        speed.  Where the window leaves the image (``img``'s edges are the image's) its edge pixels
        are repeated."""
        a0, b0, side = window
        H, W = mask.shape
        ca0, cb0, ca1, cb1 = max(a0, 0), max(b0, 0), min(a0 + side, W), min(b0 + side, H)
        win = img[cb0:cb1, ca0:ca1]
        if paint_in is not None:
            pin, pout = paint_in[cb0:cb1, ca0:ca1], paint_out[cb0:cb1, ca0:ca1]
            paint = [(pin, mask[cb0:cb1, ca0:ca1]), (pout, ring[cb0:cb1, ca0:ca1])]
            paint = [(p, src) for p, src in paint if np.count_nonzero(p)]
            if paint:
                win = win.copy()
                for p, src in paint:  # robot and load by the object's color, the robot outside by the ring's
                    n = np.count_nonzero(src)
                    if n:
                        win[p] = _mean_color(win, src, n)
        pads = (cb0 - b0, b0 + side - cb1, ca0 - a0, a0 + side - ca1)
        if any(pads):
            win = cv2.copyMakeBorder(np.ascontiguousarray(win), *pads, cv2.BORDER_REPLICATE)
        interp = cv2.INTER_AREA if side > self.thumb else cv2.INTER_LINEAR
        return cv2.resize(win, (self.thumb, self.thumb), interpolation=interp)


def _mean_color(win: np.ndarray, where: np.ndarray, n: int) -> np.ndarray:
    """Mean color of ``win``'s ``n`` pixels in ``where``, as numpy's mean computes it (exact integer
    sums divided by the count) but through OpenCV, which is faster on small windows: its mean is the
    sum times 1 / count, so the sum is recovered by rounding."""
    return np.rint(np.array(cv2.mean(win, mask=where.view(np.uint8))[:3]) * n) / n


def _pixels_within(mask: np.ndarray, own: np.ndarray, box: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Per frame, how many of ``mask``'s pixels (``own`` of them, within its boxes ``box``) lie
    within the boxes ``other``; only frames whose boxes overlap in part are counted pixel by pixel."""
    lo, hi = np.maximum(box[:, :2], other[:, :2]), np.minimum(box[:, 2:], other[:, 2:])
    out = np.zeros(len(mask), np.int64)
    overlap = (hi > lo).all(1)
    whole = overlap & (lo == box[:, :2]).all(1) & (hi == box[:, 2:]).all(1)
    out[whole] = own[whole]
    for t in np.nonzero(overlap & ~whole)[0]:
        out[t] = np.count_nonzero(mask[t, lo[t, 1]:hi[t, 1], lo[t, 0]:hi[t, 0]])
    return out


def _region(boxes: np.ndarray, ring: int, windows: np.ndarray, H: int, W: int) -> tuple[slice, slice]:
    """Rows and columns of the frames that hold every box with ``ring`` pixels around it and every
    crop window (a0, b0, side), within the image."""
    a0, b0, side = windows.T
    x0 = max(0, int(min(boxes[:, 0].min() - ring, a0.min())))
    y0 = max(0, int(min(boxes[:, 1].min() - ring, b0.min())))
    x1 = min(W, int(max(boxes[:, 2].max() + ring, (a0 + side).max())))
    y1 = min(H, int(max(boxes[:, 3].max() + ring, (b0 + side).max())))
    return slice(y0, y1), slice(x0, x1)


def _crop_windows(boxes: np.ndarray, scale: float, min_side: int = 8) -> np.ndarray:
    """(N, 3) square crop windows a0, b0, side around ``boxes`` (N, 4): ``scale`` x the longer
    side, centred (rounded half to even, as Python's round)."""
    b = boxes.astype(np.float64)
    side = np.maximum(min_side, np.round(np.maximum(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]) * scale))
    a0 = np.round((b[:, 0] + b[:, 2]) / 2 - side / 2)
    b0 = np.round((b[:, 1] + b[:, 3]) / 2 - side / 2)
    return np.stack([a0, b0, side], 1).astype(np.int64)


def _convex_hull(mask: np.ndarray) -> np.ndarray:
    pts = cv2.findNonZero(mask.view(np.uint8))
    out = np.zeros(mask.shape, np.uint8)
    if pts is not None:
        cv2.fillConvexPoly(out, cv2.convexHull(pts), 1)
    return out.astype(bool)
