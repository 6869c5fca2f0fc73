"""``propagate``: the weight-free tracker. Masks from one marked frame, carried through the video.

The camera is fixed and the scene changes only where the robot is, so most pixels keep their label
from one frame to the next. Each object is a layer: its extent (where it is, seen or hidden by the
hand or another object) and its look there. Per frame:

1. the robot finds its shift since the last frame by robust template matching of its own pixels;
   an object moves only with the hand touching it, by the hand's shift, and only if that fits its
   seen pixels clearly better than staying put (a hand passing in front of it is no move);
2. a pixel goes to the layer whose (shifted) look it matches: an object first, then the hand, then
   the background as last seen there (a memory of the empty scene, learned as it is uncovered);
   a layer's colours, as the marked frame shows them, count too;
3. a pixel nothing explains (a burner starting to glow, fingers opening, the scene seen for the
   first time) goes by colour among the classes near it, keeping its label unless another is much
   likelier;
4. an object not fully seen is looked for by its marked look (also turned a little: the hand turns
   what it carries) near its extent and the hand, and put there if that look fits more of it (an
   object set down looks much as it did when marked);
5. once an object the hand moved has come to rest and the hand has left it, GrabCut cuts it out
   afresh around where it is (what it lost or took while carried is mended from the image itself).

With the robot's model and the camera's calibration (:mod:`track.robot`) the robot is a layer that
needs no estimating: its exact mask, rendered from the proprioception, is given for every frame.
Its pixels are the robot's and never an object's; an object's pixels under it are known to be
hidden, not lost; a pixel is never given to the hand by its colour; and an object the hand touches
moves by the hand's known motion in the image (its projected position), not by template matching.
Every object at rest is then cut out afresh by GrabCut once nothing is near it (laid out at an
episode's start, or passed over by another moving object), not only one the hand set down.

A new episode of a fixed scene starts near the marked layout: each class is found by template
matching of its marked look near its marked place (:meth:`Propagator.start`). Numpy and OpenCV
only; about 8 ms a frame at 128 x 128 on one core.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from track.marks import grabcut

BG = 0  # label of the background; objects are 1..K, the robot K + 1
#: bounds of every setting: a search radius of 10^8 pixels would ask for petabytes before failing
MAX_PIXELS, MAX_SAMPLES, MAX_FLOAT = 4096, 1_000_000, 1000.0


@dataclass(frozen=True)
class PropagateConfig:
    """Settings of the weight-free tracker (``vis2plan track --method propagate``)."""

    change: int = 10  # a pixel changed when a colour channel moved by more than this (0-255)
    match: int = 28  # colour error under which a pixel agrees with a class's shifted template
    memory_match: int = 12  # colour error under which a pixel agrees with the remembered background
    stickiness: float = 4.0  # by colour, a pixel keeps its label unless another is this much likelier
    object_bias: float = 0.25  # an object's error counts this much against the hand's and the background's
    min_seen: float = 0.3  # an object moves only while this fraction of its extent is seen
    refind_every: int = 2  # frames between looks for objects by their marked look
    refind_seen: float = 0.9  # an object seen this much of its marked area is not looked for
    refind_match: int = 22  # colour error under which a pixel fits the marked look
    refind_fit: float = 0.5  # the marked look must fit this fraction of its area...
    refind_gain: float = 0.1  # ... and this fraction more than is seen now
    refind_turn: int = 15  # the marked look is also looked for turned this many degrees either way (0: not)
    colour_weight: float = 1.0  # score per decade a class's colour is less likely than the likeliest's
    settle: int = 10  # frames after its last move an object's extent may still shrink
    touch: int = 3  # pixels within which the hand touches an object (only then can it move)
    #: with the robot rendered, pixels within which its exact mask may carry an object (the pan
    #: held by the end of a handle the tracker lost); the move must still fit clearly better
    hand_reach: int = 10
    move_margin: float = 2.0  # how much better (mean colour error) a shift must fit than staying
    min_piece: float = 0.15  # an object's piece under this fraction of its largest piece is dropped
    search: int = 8  # pixels a class may move between frames
    reach: int = 3  # pixels a class may grow beyond its shifted mask by colour in one frame
    samples: int = 256  # template pixels used to find a class's shift
    bins: int = 16  # colour histogram bins per channel
    start_search: int = 24  # pixels around its marked place a class is looked for in a new episode
    settle_cut: int = 6  # pixels around a moved object GrabCut cuts it out again in, once at rest (0: never)

    def __post_init__(self):
        import math

        for name, f in self.__dataclass_fields__.items():  # NaN or 1e308 would pass the checks below
            v = getattr(self, name)
            if isinstance(v, float) and not (math.isfinite(v) and 0 <= v <= MAX_FLOAT):
                raise ValueError(f"{name} must be a number from 0 to {MAX_FLOAT:g}, not {v}")
            if isinstance(v, int) and v > (MAX_SAMPLES if name == "samples" else MAX_PIXELS):
                raise ValueError(f"{name} must be at most {MAX_SAMPLES if name == 'samples' else MAX_PIXELS}, not {v}")
        if not 2 <= self.bins <= 64:
            raise ValueError(f"bins must be 2..64, not {self.bins}")
        for name in ("search", "samples", "refind_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, not {getattr(self, name)}")
        for name in ("change", "match", "memory_match", "refind_match", "refind_turn", "reach", "touch", "hand_reach", "settle",
                     "start_search", "settle_cut"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must not be negative, not {getattr(self, name)}")

    def to_dict(self) -> dict:
        return asdict(self)


def config_from_settings(settings: dict, method: str = "propagate") -> PropagateConfig:
    """A :class:`PropagateConfig` from ``--set NAME=VALUE`` settings (strings, or values already
    typed by a library caller); an unknown name or a bad value is a one-line error."""
    from track.run import TrackError

    fields = PropagateConfig.__dataclass_fields__
    bad = sorted(set(settings) - set(fields))
    if bad:
        raise TrackError(f"unknown {method} setting {bad[0]!r}; settings are {', '.join(sorted(fields))}")
    values = {}
    try:
        for k, v in settings.items():
            values[k] = type(getattr(PropagateConfig, k))(v)
        return PropagateConfig(**values)
    except (TypeError, ValueError) as e:
        raise TrackError(f"bad {method} setting ({e})") from None


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    if r <= 0:
        return mask
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    return cv2.dilate(mask.astype(np.uint8), k).astype(bool)


def _outline(mask: np.ndarray) -> np.ndarray:
    """The convex outline of a non-empty ``mask`` (bool)."""
    hull = np.zeros(mask.shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(np.argwhere(mask)[:, ::-1].astype(np.int32)), 1)
    return hull.astype(bool)


def _shift(a: np.ndarray, dy: int, dx: int, fill=0) -> np.ndarray:
    """``a`` moved by (dy, dx): out[y + dy, x + dx] = a[y, x]; always a new array (a state's look
    is written into as it tracks, and must never be the marked frame itself)."""
    if dy == 0 and dx == 0:
        return a.copy()
    out = np.full_like(a, fill)
    H, W = a.shape[:2]
    ys, yd = (slice(0, H - dy), slice(dy, H)) if dy >= 0 else (slice(-dy, H), slice(0, H + dy))
    xs, xd = (slice(0, W - dx), slice(dx, W)) if dx >= 0 else (slice(-dx, W), slice(0, W + dx))
    out[yd, xd] = a[ys, xs]
    return out


def _error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-pixel colour error: the largest channel difference."""
    c0, c1, c2 = cv2.split(cv2.absdiff(a, b))
    return cv2.max(cv2.max(c0, c1), c2).astype(np.int32)


class ColourModel:
    """Colour histograms of the classes in the marked frame: p(colour | class), smoothed."""

    def __init__(self, image: np.ndarray, labels: np.ndarray, n_classes: int, bins: int):
        self.bins = bins
        idx = self.index(image)
        h = np.zeros((n_classes, bins ** 3), np.float64)
        for c in range(n_classes):
            sel = labels == c
            if sel.any():
                h[c] = np.bincount(idx[sel], minlength=bins ** 3)
        # a little mass to neighbouring colours: a shade not seen in the marked frame still counts
        h = h.reshape(n_classes, bins, bins, bins)
        for ax in (1, 2, 3):
            h = h + 0.5 * (np.roll(h, 1, ax) + np.roll(h, -1, ax))
        h = h.reshape(n_classes, -1)
        self.p = h / np.maximum(h.sum(1, keepdims=True), 1)
        self.logp = np.log10(self.p + 1e-6).astype(np.float32)

    def index(self, image: np.ndarray) -> np.ndarray:
        q = (image.astype(np.int32) * self.bins) >> 8
        return (q[..., 0] * self.bins + q[..., 1]) * self.bins + q[..., 2]


@dataclass
class _State:
    labels: np.ndarray  # (H, W) int8
    image: np.ndarray  # the last frame
    memory: np.ndarray  # (H, W, 3) the background as last seen
    known: np.ndarray  # (H, W) bool: the background was seen there
    extent: list  # per object (index 1..K): (H, W) bool, where it is, seen or hidden by something
    look: list  # per object: (H, W, 3) its appearance within its extent, as last seen
    frame: int = 0
    since_moved: list = None  # per object: frames since it last moved
    #: per object: to be cut out afresh at rest: True (moved since its last cut), "again" (not
    #: moved, but laid out at the start or passed over, robot given), False
    pending: list = None
    hand: np.ndarray | None = None  # the hand's (x, y) in the image, when the robot is rendered
    carry: list = None  # per object: the hand's motion (dy, dx) not yet applied to it (sub-pixel)

    def __post_init__(self):
        if self.since_moved is None:
            self.since_moved = [0] * len(self.extent)
        if self.pending is None:
            self.pending = [False] * len(self.extent)
        if self.carry is None:
            self.carry = [np.zeros(2) for _ in self.extent]


class Propagator:
    """Tracks ``n_objects`` objects (labels 1..K) and, if ``robot``, the robot (label K + 1) from
    the label image of one marked frame (0 = background).

    Each object is a layer: its extent (the pixels it covers, whether seen or hidden by the hand or
    another object) and its look there; it is seen where the image agrees with its look, so an
    object the hand passed in front of is seen again once the hand has gone."""

    def __init__(self, marked_image: np.ndarray, marked_labels: np.ndarray, n_objects: int, robot: bool,
                 cfg: PropagateConfig = PropagateConfig()):
        self.cfg = cfg
        self.K = n_objects
        self.robot = robot
        self.n_classes = n_objects + 1 + int(robot)
        self.marked_image = np.ascontiguousarray(marked_image)
        self.marked_labels = marked_labels.astype(np.int8)
        self.colours = ColourModel(marked_image, marked_labels, self.n_classes, cfg.bins)
        # each object's marked look, turned by each of the angles it is looked for at: a list of
        # (image patch, mask patch, area) per object
        self._templates = [None]
        # (0, -10, 10, -20, 20 fitted the pan a little better on the development play, 15 % slower)
        angles = [0, -cfg.refind_turn, cfg.refind_turn] if cfg.refind_turn else [0]
        for c in range(1, n_objects + 1):
            m = self.marked_labels == c
            if not m.any():
                self._templates.append(None)
                continue
            ys, xs = np.nonzero(m)
            centre = (float(xs.mean()), float(ys.mean()))
            turned = []
            for a in angles:
                R = cv2.getRotationMatrix2D(centre, a, 1.0)
                im = self.marked_image if a == 0 else cv2.warpAffine(self.marked_image, R, m.shape[::-1],
                                                                      flags=cv2.INTER_NEAREST)
                mk = m if a == 0 else cv2.warpAffine(m.astype(np.uint8), R, m.shape[::-1],
                                                     flags=cv2.INTER_NEAREST) > 0
                ys, xs = np.nonzero(mk)
                y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
                M = np.repeat(mk[y0:y1, x0:x1, None], 3, 2).astype(np.uint8)
                turned.append((np.ascontiguousarray(im[y0:y1, x0:x1]), M, int(mk.sum())))
            self._templates.append(turned)
        s = cfg.search
        dy, dx = np.mgrid[-s:s + 1, -s:s + 1]
        self._shifts = np.stack([dy.ravel(), dx.ravel()], 1)
        self._shift_cost = 1e-3 * np.abs(self._shifts).sum(1)  # ties go to the smaller shift
        self._zero, self._zero_cost = np.zeros((1, 2), int), np.zeros(1)
        self._coarse = self._shifts[(self._shifts % 2 == 0).all(1)]
        self._coarse_cost = 1e-3 * np.abs(self._coarse).sum(1)
        self._fine = np.stack(np.mgrid[-1:2, -1:2], -1).reshape(-1, 2)

    # ------------------------------------------------------------------ shifts
    def _best_shift(self, prev: np.ndarray, cur: np.ndarray, mask: np.ndarray, shifts: np.ndarray,
                    shift_cost: np.ndarray) -> tuple[int, int, float]:
        """The shift (dy, dx) carrying ``mask``'s pixels of ``prev`` onto ``cur`` best, and its
        mean (truncated) colour error."""
        ys, xs = np.nonzero(mask)
        n = len(ys)
        if n > self.cfg.samples:  # an even subsample: deterministic, spread over the mask
            pick = np.linspace(0, n - 1, self.cfg.samples).astype(int)
            ys, xs = ys[pick], xs[pick]
        H, W = mask.shape
        Y = ys[:, None] + shifts[None, :, 0]
        X = xs[:, None] + shifts[None, :, 1]
        valid = (Y >= 0) & (Y < H) & (X >= 0) & (X < W)
        e = np.abs(cur[np.clip(Y, 0, H - 1), np.clip(X, 0, W - 1)].astype(np.int16)
                   - prev[ys, xs][:, None].astype(np.int16)).max(-1)
        cap = 2 * self.cfg.match
        e = np.where(valid, np.minimum(e, cap), cap)
        score = e.mean(0) + shift_cost
        k = int(np.argmin(score))
        return int(shifts[k, 0]), int(shifts[k, 1]), float(score[k])

    def _search(self, prev: np.ndarray, cur: np.ndarray, mask: np.ndarray) -> tuple[int, int, float]:
        """:meth:`_best_shift` over every shift within ``search``, coarse to fine: every second
        shift first, then the 3 x 3 around the best (a third of the work; on the kitchen's
        development play the masks' IoU came out the same as with the full search)."""
        dy, dx, _ = self._best_shift(prev, cur, mask, self._coarse, self._coarse_cost)
        fine = self._fine + (dy, dx)
        return self._best_shift(prev, cur, mask, fine, 1e-3 * np.abs(fine).sum(1))

    # ------------------------------------------------------------------ start of an episode
    def start(self, image: np.ndarray, labels: np.ndarray | None = None, robot=None) -> _State:
        """The tracker's state at an episode's first frame: ``labels`` if the frame is marked, else
        each class found near its marked place by its marked appearance. ``robot``: the frame's
        rendered robot ``(mask, hand xy)``, if known."""
        image = np.ascontiguousarray(image)
        extent, look = [None], [None]
        unmarked = labels is None and robot is not None
        if labels is None:
            labels = np.zeros(image.shape[:2], np.int8)
            s = self.cfg.start_search
            dy, dx = np.mgrid[-s:s + 1, -s:s + 1]
            shifts = np.stack([dy.ravel(), dx.ravel()], 1)
            cost = 1e-3 * np.abs(shifts).sum(1)
            # the robot last: the objects it hides are found first, the hand paints over them
            for c in list(range(1, self.K + 1)) + ([self.K + 1] if self.robot and robot is None else []):
                m = self.marked_labels == c
                if not m.any():
                    continue
                ddy, ddx, _ = self._best_shift(self.marked_image, image, m, shifts, cost)
                moved = _shift(m, ddy, ddx, False)
                seen = _shift(self.marked_image, ddy, ddx)
                labels[moved & (_error(image, seen) < self.cfg.match)] = c
                if c <= self.K:
                    extent.append(moved)
                    look.append(seen)
        else:
            labels = labels.astype(np.int8)
            for c in range(1, self.K + 1):
                extent.append(labels == c)
                look.append(image.copy())
        hand = None
        if robot is not None:
            mask, hand = robot[:2]
            labels = labels.copy()
            labels[labels == self.K + 1] = BG
            labels[mask] = self.K + 1
            hand = np.asarray(hand, np.float64)
        known = labels == BG
        st = _State(labels, image, image.copy(), known, extent, look, hand=hand)
        if unmarked:  # laid out at rest, from the marked look: cut out afresh once the hand is away
            st.pending = [False] + ["again"] * self.K
            st.since_moved = [self.cfg.settle] * (self.K + 1)
        return st

    # ------------------------------------------------------------------ one frame
    def step(self, st: _State, image: np.ndarray, robot=None) -> np.ndarray:
        """The labels of ``image``, the frame after the state's; the state is updated. ``robot``:
        the frame's rendered robot ``(mask, hand xy)`` (then the robot is not estimated)."""
        cfg = self.cfg
        image = np.ascontiguousarray(image)
        prev, L = st.image, st.labels
        H, W = L.shape
        K = self.K
        R = K + 1 if self.robot else None
        changed = _error(image, prev) > cfg.change
        colour = self.colours.index(image)
        # each class's error, scaled by its own threshold: below 1 it explains the pixel
        score = np.full((self.n_classes, H, W), np.inf, np.float32)
        moved = np.zeros(self.n_classes, bool)
        robot_now = None
        given = robot is not None
        if given:  # the robot rendered from its model: exact, nothing to estimate
            robot_now, hand_xy = robot[:2]
            behind = robot[2] if len(robot) > 2 else None
            hand_xy = np.asarray(hand_xy, np.float64)
            motion = (hand_xy - st.hand)[::-1] if st.hand is not None else np.zeros(2)  # (dy, dx)
            st.hand = hand_xy
            m = L == R
            moved[R] = bool(np.abs(motion).max() > 0.05) or bool((m != robot_now).any())
            near_hand = _dilate(m | robot_now, cfg.hand_reach)
        elif R is not None:
            m = L == R
            dy = dx = 0
            if m.any() and changed.any():
                dy, dx, _ = self._search(prev, image, m)
            moved[R] = dy != 0 or dx != 0
            hand = (dy, dx)
            robot_now = _shift(m, dy, dx, False)
            score[R] = np.where(robot_now, _error(image, _shift(prev, dy, dx)) / cfg.match, np.inf)
            near_hand = _dilate(m | robot_now, cfg.touch)
        for c in range(1, K + 1):
            E, A = st.extent[c], st.look[c]
            if not E.any():
                continue
            seen = L == c
            dy = dx = 0
            touching = R is not None and moved[R] and near_hand[E].any()
            if given and moved[R] and st.since_moved[c] < cfg.settle and not (0 <= hand_xy[0] < W and 0 <= hand_xy[1] < H):
                touching = True  # carried on by a hand gone out of the picture (what shows of the arm is far)
            if given:  # the hand's known motion since the object last moved with it (sub-pixel)
                total = st.carry[c] + motion if touching else np.zeros(2)
            if R is None:
                candidates, cost = self._shifts, self._shift_cost
            elif touching and seen.any() and seen.sum() >= cfg.min_seen * (E & ~robot_now if given else E).sum() \
                    and not (given and (np.round(total) == 0).all()):
                # (of what the hand, when known, leaves in sight: fingers round a bowl hide most of it)
                # (an object wholly hidden shows nothing to fit a move to: it stays)
                # an object moves only with the hand touching it, and as the hand does
                if given:  # carried by the hand's known motion (a whole pixel at least), give or take one
                    candidates = self._fine + np.round(total).astype(int)
                    cost = 1e-3 * np.abs(candidates - total).sum(1)
                else:
                    candidates, cost = np.array([hand]), np.zeros(1)
            else:
                candidates = None
            if candidates is not None and changed[_dilate(E, cfg.search)].any():
                # a shift must explain its pixels clearly better than staying put (a hand passing
                # in front of it is no move)
                dy, dx, sc = self._best_shift(A, image, seen, candidates, cost)
                if dy or dx:
                    stay = self._best_shift(A, image, seen, self._zero, self._zero_cost)[2]
                    if stay - sc < cfg.move_margin:
                        dy = dx = 0
            if given:
                # moved: what is left of the hand's motion is kept; not moved while the hand moved
                # clearly: not carried (the hand reaching past it); else the motion adds up
                if dy or dx:
                    st.carry[c] = total - (dy, dx)
                else:
                    st.carry[c] = total if np.abs(total).max() <= 1.5 else np.zeros(2)
            if dy or dx:
                moved[c] = True
                E = st.extent[c] = _shift(E, dy, dx, False)
                A = st.look[c] = _shift(A, dy, dx)
            score[c] = np.where(E, _error(image, A) / cfg.match, np.inf)
        memory_error = _error(image, st.memory)
        score[BG] = np.where(st.known, memory_error / cfg.memory_match, np.inf)
        # within its extent an object that looks as it did is seen, whatever else fits too: the
        # hand's template, shifted, also fits the pixels of an object it carries
        score[1:K + 1] *= cfg.object_bias
        # the classes moving lately (the robot and the background never count)
        moving = np.zeros(self.n_classes, bool)
        moving[1:K + 1] = moved[1:K + 1] | (np.asarray(st.since_moved[1:K + 1]) < cfg.settle)
        bare = None
        if given:
            bare = st.known & (memory_error < cfg.memory_match)  # the background, seen as remembered
            # an object moving where the background is known and seen as remembered gets no bias:
            # the pan slid into the dark shelf is hidden by it, though the shelf is as dark as the pan
            for c in np.nonzero(moving)[0]:
                score[c][bare] /= cfg.object_bias
        # a class's colours count too: a decade less likely than the likeliest class costs
        # ``colour_weight`` (the hand's pixels do not become the pan's because both moved alike)
        logp = self.colours.logp[:, colour]  # (classes, H, W)
        # with the robot given, a colour the fingers have counts against no object: the hand's
        # pixels are known, and grey fingers are no reason to doubt a grey pan
        likeliest = logp[:R].max(0) if given else logp.max(0)
        score[1:] += cfg.colour_weight * (likeliest - logp[1:])
        best = score.argmin(0)
        best_score = np.take_along_axis(score, best[None], 0)[0]
        new = np.where(best_score < 1, best, -1).astype(np.int8)
        # unchanged pixels of an object that did not move keep their label (the hand's are
        # decided afresh: where the hand left the background as remembered, it is background)
        keep = ~changed & ~moved[L] & (L != (R if R is not None else -1))
        new[keep] = L[keep]
        undecided = new < 0
        if undecided.any():
            ys, xs = np.nonzero(undecided)
            p = self.colours.p[:, colour[ys, xs]]  # (classes, n)
            prev_lab = L[ys, xs]
            allowed = np.zeros_like(p, bool)
            allowed[BG] = True
            holds = np.zeros(len(ys), bool)  # the previous label's class still covers the pixel
            if R is not None and not given:
                allowed[R] = True  # what changed unexplained is most often the hand
                holds |= (prev_lab == R) & robot_now[ys, xs]
            inside = np.zeros(len(ys), np.int8)  # uncovered inside an object's outline: likely it
            for c in range(1, K + 1):
                E = st.extent[c]
                allowed[c] = _dilate(E, cfg.reach)[ys, xs]
                holds |= (prev_lab == c) & E[ys, xs]
                if given and E.any():
                    # a pixel the hand or a carried object uncovers within an object's convex outline
                    # (the burner under a pan lifted off the stove) may be that object's, seen now
                    there = _outline(E)[ys, xs] & (prev_lab != BG) & (prev_lab != c)
                    allowed[c] |= there
                    inside[there & (inside == 0)] = c
            holds |= prev_lab == BG
            if given:
                # with the robot known, nothing but the hand and the objects tracked can stand in front
                # of a resting object: where its extent lies and the background was never seen, a new
                # colour is the object's own (a burner lighting up), not the background
                resting = np.zeros(len(ys), bool)
                for c in range(1, K + 1):
                    if st.since_moved[c] > cfg.settle:
                        resting |= st.extent[c][ys, xs]
                allowed[BG] &= st.known[ys, xs] | ~resting
            p = np.where(allowed, p, 0)
            p[prev_lab[holds], np.nonzero(holds)[0]] *= cfg.stickiness
            fallback = np.where(holds, prev_lab, np.where(inside > 0, inside, BG))
            new[ys, xs] = np.where(p.max(0) < 1e-6, fallback, p.argmax(0))
        if given:  # the robot's pixels are its own, and no other pixel is the robot's
            front = robot_now
            if behind is not None:
                # but where the robot lies well behind its hand (the arm's base), an object moving
                # with the hand whose look fits there, in a colour more its own than the robot's,
                # stands in front of it (the dark pan held up; not the white bowl on the white base)
                cls = np.maximum(new, 0).astype(np.intp)[None]
                own = np.take_along_axis(logp, cls, 0)[0] > logp[R]
                fits = np.take_along_axis(score, cls, 0)[0] < 1  # not grown to it by colour
                front = robot_now & ~(behind & moving[cls[0]] & own & fits)
            new[(new == R) & ~robot_now] = BG
            new[front] = R
        new = self._clean(new, front if given else None, st.extent)
        st.frame += 1
        if st.frame % cfg.refind_every == 0:
            new = self._refind(st, image, new, robot_now if given else None, bare)
            if given:
                new[front] = R
        # layers: an object's extent is where it is seen and where something stands in front of
        # it; only an object moved lately loses the pixels that show background (the pan slid into
        # the shelf): a resting one keeps its extent, to be seen there again
        for c in range(1, K + 1):
            seen = new == c
            st.look[c][seen] = image[seen]
            if moved[c]:
                st.since_moved[c] = 0
            else:
                st.since_moved[c] += 1
            if st.since_moved[c] <= cfg.settle:
                # (with the robot given, only where the background shows as remembered: the grey rim
                # of a white bowl carried over the table, not taken for the object, is still its)
                st.extent[c] = seen | (st.extent[c] & ((new != BG) if bare is None else ~((new == BG) & bare)))
            else:
                st.extent[c] |= seen
            if given and st.since_moved[c] == cfg.settle and st.pending[c]:
                # an object set down on another lies in front of it: what it covers is no longer
                # the other's to claim (the pan on the stove), until it leaves again; but where the
                # other still looks as it did, it shows (the stove's knob beside the dark pan), and
                # where the hand stands in front, nothing tells (the knob under the arm)
                for o in range(1, K + 1):
                    if o != c:
                        st.extent[o] &= ~(st.extent[c] & (_error(image, st.look[o]) >= cfg.match) & ~robot_now)
        if cfg.settle_cut:
            hand = (new == R) if R is not None else np.zeros_like(new, bool)
            # with the robot given, a resting object another moving object passed over is cut out
            # afresh once it is seen again (the white bowl's grey rim, lost under the dark pan carried
            # across it, is not seen as the look it had again), once neither is near it
            # (none while nothing moves: most frames)
            passing = np.isin(new, np.nonzero(moving)[0]) if given and moving.any() else None
            for c in range(1, K + 1):
                other = None if passing is None else passing & (new != c)  # another moving object
                if moved[c]:
                    st.pending[c] = True
                elif other is not None and st.since_moved[c] > cfg.settle and (other & st.extent[c]).any():
                    st.pending[c] = "again"
                elif st.pending[c] and st.since_moved[c] >= cfg.settle:
                    near = _dilate(st.extent[c], cfg.settle_cut + 2)
                    # (cut again only with nothing set down since lying by it: not the stove with the
                    # pan just set down on it, whose pixels the stove's cut would take)
                    over = st.pending[c] == "again" and any(
                        cfg.settle <= st.since_moved[o] < st.since_moved[c] and (st.extent[o] & near).any()
                        for o in range(1, K + 1) if o != c)
                    if over:
                        st.pending[c] = False
                    elif not (hand & near).any() and not (other is not None and (other & near).any()):
                        new = self._cut(st, image, new, c, robot_now if given else None)
                        st.pending[c] = False
        # the background memory learns what it sees where nothing else is, where it had not seen
        # the background before or sees it as it was (a hand just as grey as the wall behind it,
        # taken for background for a frame, does not become the memory of the wall)
        bg = (new == BG) & (~st.known | (memory_error < cfg.memory_match))
        if given:  # nothing but the hand and the objects stands in front of a resting object: its
            # extent is not learnt as background where that was never seen (a piece cut off for a frame)
            for c in range(1, K + 1):
                if st.since_moved[c] > cfg.settle:
                    bg &= st.known | ~st.extent[c]
        st.memory[bg] = image[bg]
        st.known |= bg
        st.labels, st.image = new, image
        return new

    def track(self, images: np.ndarray, t0: int = 0, labels: np.ndarray | None = None, robot=None) -> np.ndarray:
        """(T, H, W) int8 labels of ``images`` (T, H, W, 3), followed forward and backward from
        frame ``t0``, whose labels are ``labels`` (None: laid out by :meth:`start`). ``robot``:
        the rendered robot of every frame, ``(masks (T, H, W) bool, hand (T, 2) xy[, behind (T, H, W) bool])``, or None."""
        out = np.zeros(images.shape[:3], np.int8)
        at = (lambda t: None) if robot is None else (lambda t: tuple(r[t] for r in robot))
        for k, order in enumerate((range(t0 + 1, len(images)), range(t0 - 1, -1, -1))):
            if k and not order:
                break
            st = self.start(images[t0], labels, at(t0))
            out[t0] = st.labels
            for t in order:
                out[t] = self.step(st, images[t], at(t))
        return out

    def _refind(self, st: _State, image: np.ndarray, new: np.ndarray, robot: np.ndarray | None = None,
                bare: np.ndarray | None = None) -> np.ndarray:
        """Each object not fully seen is looked for by its marked look, near its extent and near
        the hand; where that look fits more of it than is tracked, the object is put there (an
        object set down after being carried looks as it did when marked)."""
        cfg = self.cfg
        H, W = new.shape
        R = self.K + 1 if self.robot else None
        # with the robot given, the look fits nothing the background memory explains as well
        # (``bare``: the background seen as remembered): the dark pan's look fits the dark shelf it
        # was pushed under, and the wall behind
        for c in range(1, self.K + 1):
            if self._templates[c] is None:
                continue
            area = self._templates[c][0][2]
            seen = int((new == c).sum())
            if seen >= cfg.refind_seen * area:
                continue
            region = st.extent[c] | ((new == R) if R is not None else False)
            if not region.any():
                region = np.ones_like(new, bool)
            ys, xs = np.nonzero(region)
            best = None
            for T, M, _ in self._templates[c]:
                h, w = M.shape[:2]
                r = cfg.search
                sy0, sy1 = max(0, ys.min() - h // 2 - r), min(H, ys.max() + h // 2 + r + 1)
                sx0, sx1 = max(0, xs.min() - w // 2 - r), min(W, xs.max() + w // 2 + r + 1)
                if sy1 - sy0 < h or sx1 - sx0 < w:
                    continue
                res = cv2.matchTemplate(image[sy0:sy1, sx0:sx1], T, cv2.TM_SQDIFF, mask=M)
                _, _, (bx, by), _ = cv2.minMaxLoc(np.nan_to_num(res, nan=np.inf))
                py, px = sy0 + by, sx0 + bx
                inside = M[..., 0] > 0
                fits = (_error(image[py:py + h, px:px + w], T) < cfg.refind_match) & inside
                if bare is not None:
                    fits &= ~bare[py:py + h, px:px + w]
                if best is None or fits.sum() > best[0].sum():
                    best = (fits, inside, T, py, px)
            if best is None:
                continue
            fits, inside, T, py, px = best
            h, w = inside.shape
            if robot is not None:
                # the hand's pixels are known: the look need fit only where the hand does not hide
                # it, and where it fits well it adds the pixels it fits to what is tracked
                visible = int((inside & ~robot[py:py + h, px:px + w]).sum())
                # (where it is now: a look found elsewhere adds no second copy to its extent)
                here = (st.extent[c][py:py + h, px:px + w] & inside).sum() >= 0.5 * inside.sum()
                if here and fits.sum() >= max(cfg.refind_fit * visible, 1) and fits.sum() < seen + cfg.refind_gain * visible:
                    ok = np.zeros_like(new, bool)
                    ok[py:py + h, px:px + w] = fits
                    ok &= ~robot & ((new == BG) | (new == c))
                    new[ok] = c
                    st.extent[c][py:py + h, px:px + w] |= inside
                    continue
            if fits.sum() < max(cfg.refind_fit * area, seen + cfg.refind_gain * area):
                continue
            E = np.zeros_like(new, bool)
            E[py:py + h, px:px + w] = inside
            st.look[c][py:py + h, px:px + w][inside] = T[inside]
            new[new == c] = BG
            ok = np.zeros_like(E)
            ok[py:py + h, px:px + w] = fits
            new[ok] = c
            st.extent[c] = E
        return new

    def _cut(self, st: _State, image: np.ndarray, new: np.ndarray, c: int, robot: np.ndarray | None = None) -> np.ndarray:
        """Object ``c``, come to rest, cut out afresh by GrabCut within ``settle_cut`` pixels of
        where it is: its seen pixels (eroded) surely its, its extent probably, the band around
        probably not, the hand surely not. Pixels it gives up go to another object whose extent
        covers them, else to the background."""
        cfg = self.cfg
        H, W = new.shape
        seen = new == c
        # (with the robot given, a pixel wider: GrabCut gives back a rim it takes for the band around)
        core = _dilate(st.extent[c] | seen, int(robot is not None))
        if not core.any():
            return new
        region = _dilate(core, cfg.settle_cut)
        ys, xs = np.nonzero(region)
        y0, y1, x0, x1 = max(0, ys.min() - 2), min(H, ys.max() + 3), max(0, xs.min() - 2), min(W, xs.max() + 3)
        init = np.full((y1 - y0, x1 - x0), cv2.GC_BGD, np.uint8)
        init[region[y0:y1, x0:x1]] = cv2.GC_PR_BGD
        init[core[y0:y1, x0:x1]] = cv2.GC_PR_FGD
        sure = cv2.erode(seen.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        init[sure[y0:y1, x0:x1]] = cv2.GC_FGD
        if self.robot:
            init[(new == self.K + 1)[y0:y1, x0:x1]] = cv2.GC_BGD
        if robot is not None:
            # another object at rest, seen beyond this one's outline where it was and as it was, is
            # none of this one's (the stove's dark knob behind the dark pan just set down on it;
            # inside the outline the pan's own dark pixels may still look like the burner under it)
            win = (slice(y0, y1), slice(x0, x1))
            beyond = ~_outline(seen)[win] if seen.any() else np.ones(init.shape, bool)
            # one set down after this one lies on it where they meet, and is none of it anywhere (the
            # bowl on the stove, when the stove is cut out afresh)
            for o in range(1, self.K + 1):
                if o != c and st.since_moved[o] > cfg.settle:
                    shown = (new[win] == o) & (_error(image[win], st.look[o][win]) < cfg.match)
                    init[shown if st.since_moved[o] < st.since_moved[c] else shown & beyond] = cv2.GC_BGD
        if not (init == cv2.GC_FGD).any() or not ((init == cv2.GC_BGD) | (init == cv2.GC_PR_BGD)).any():
            return new
        fg = np.zeros_like(seen)
        fg[y0:y1, x0:x1] = grabcut(image[y0:y1, x0:x1], init, seed=0, iters=3)
        lost = seen & ~fg
        new[fg] = c
        if lost.any():
            give = np.zeros(lost.sum(), np.int8)
            for o in range(1, self.K + 1):
                if o != c:
                    give[(give == 0) & st.extent[o][lost]] = o
            new[lost] = give
        st.extent[c] = fg
        st.look[c][fg] = image[fg]
        return self._clean(new, robot, st.extent)

    def _clean(self, labels: np.ndarray, robot: np.ndarray | None = None, extent: list | None = None) -> np.ndarray:
        """Each class keeps its main pieces: a piece under ``min_piece`` of its largest is given
        to the background (strays grown by colour next to the hand, a resting object the hand's
        label took for a while: the hand is one piece). A rendered ``robot`` mask is left as it is,
        and an object's pieces it separates where the object's ``extent`` runs on under it (the hand
        lying across the stove) are one piece."""
        for c in range(1, self.n_classes - int(robot is not None)):
            own = labels == c
            m = (own | (robot & extent[c]) if robot is not None else own).astype(np.uint8)
            n, comp, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
            if n <= 2:
                continue
            areas = np.bincount(comp[own], minlength=n)[1:] if robot is not None else stats[1:, cv2.CC_STAT_AREA]
            small = np.nonzero(areas < self.cfg.min_piece * areas.max())[0] + 1
            if len(small):
                labels[np.isin(comp, small) & own] = BG
        return labels


class PropagateMethod:
    """``--method propagate`` (the default, weight-free): :class:`Propagator` over each episode,
    from the episode's own marked frame (forward and backward from it) or else from its first frame
    laid out as the dataset's marked frame shows."""

    name = "propagate"
    takes_robot = True  # a rendered robot (--robot-model) is a layer it need not estimate

    def __init__(self, arg: str | None, marks: list, marked_images: list[np.ndarray], settings: dict | None = None,
                 seed: int = 0):
        from track.run import TrackError

        if arg:
            raise TrackError(f"the propagate method takes no checkpoint (got propagate:{arg})")
        self.cfg = config_from_settings(settings or {})
        self.marks = {m.episode: (m, im) for m, im in zip(marks, marked_images)}
        first, image = marks[0], marked_images[0]
        self.n_objects, self.robot = len(first.objects), first.robot
        self.dataset_mark = Propagator(image, first.labels, self.n_objects, self.robot, self.cfg)

    def describe(self) -> dict:
        return {"settings": self.cfg.to_dict()}

    def track_episode(self, images: np.ndarray, marked=None, robot=None) -> np.ndarray:
        """(T, H, W) int8 labels of the episode's frames ``images`` (T, H, W, 3); ``robot``: its
        rendered robot ``(masks, hand xy[, behind])`` (:class:`track.robot.RobotRenderer`), or None."""
        if marked is None:
            return self.dataset_mark.track(images, robot=robot)
        mark, image = self.marks[marked.episode]
        return Propagator(image, mark.labels, self.n_objects, self.robot, self.cfg).track(images, mark.frame,
                                                                                           mark.labels, robot)
