"""The user's marks: each object (and the robot, optionally) marked once, on one frame.

A small JSON file::

    {"frames": [{"episode": "demo_0", "frame": 0,
                 "objects": {"bowl":  {"box": [x0, y0, x1, y1]},
                             "pan":   {"points": [[x, y], [x, y]]},
                             "stove": {"label": 3}},
                 "robot": {"box": [x0, y0, x1, y1]},
                 "label_image": "marks.png"}]}

Pixel coordinates are those of the dataset's images (x right, y down; a box's x1, y1 exclusive).
A box or a few points become a mask by GrabCut (OpenCV); ``label`` takes the pixels of that value
in ``label_image`` (a PNG beside the JSON, the size of the images) as the mask as it is. The first
frame marks the whole dataset; more frames (one per episode at most) are optional, each then
starting its own episode. A single frame may also be given without the ``frames`` list.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sim.names import BadNameError, check_name, short


class MarksError(ValueError):
    """Marks that cannot be used; the message names the file and what is wrong, in one line."""


ROBOT = "robot"  # the key of the robot's mark (its pixels are kept out of the objects')
#: what a marked frame and a mark may hold: any other key is a one-line error naming it
FRAME_KEYS = {"episode", "frame", "objects", ROBOT, "label_image"}
MARK_KEYS = {"box", "points", "label"}


@dataclass
class MarkedFrame:
    """One marked frame: ``labels`` (H, W) int8, 0 background, k = objects[k - 1], and
    ``len(objects) + 1`` the robot if marked."""

    episode: str
    frame: int
    labels: np.ndarray
    objects: list[str]
    robot: bool
    robot_box: tuple[int, int, int, int] | None = None  # the robot's mark's box (x0, y0, x1, y1), if marked


def _number_list(v, n: int | None, what: str, where: str) -> list[float]:
    if not isinstance(v, list) or (n is not None and len(v) != n) or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise MarksError(f"{where}: {what} must be a list of {n or 'some'} numbers, not {short(json.dumps(v))}")
    try:
        out = [float(x) for x in v]
    except OverflowError:  # a 400-digit integer
        out = [np.inf]
    if not np.isfinite(out).all():
        raise MarksError(f"{where}: {what} holds a number too large for pixel coordinates: {short(json.dumps(v))}")
    return out


def grabcut(image: np.ndarray, init: np.ndarray, seed: int, iters: int = 5) -> np.ndarray:
    """GrabCut of RGB ``image`` from the ``cv2.GC_*`` seeds ``init``: the foreground mask. Where
    GrabCut cannot run (one colour only), what ``init`` marks as foreground."""
    cv2.setRNGSeed(seed)
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    mask = init.copy()
    bgr = np.ascontiguousarray(image[..., ::-1])
    try:
        cv2.grabCut(bgr, mask, None, bgd, fgd, iters, cv2.GC_INIT_WITH_MASK)
    except cv2.error:  # a degenerate box (all one colour): the box itself
        return (init == cv2.GC_FGD) | (init == cv2.GC_PR_FGD)
    return (mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)


def _local_grabcut(image: np.ndarray, init: np.ndarray, box: tuple[int, int, int, int], seed: int) -> np.ndarray:
    """GrabCut of ``init``'s seeds on a window around ``box`` (x0, y0, x1, y1), grown by a quarter of
    its longer side (4 px at least): the background's colours are learnt from what surrounds the
    object, not from the whole scene (whose grey stove took the grey rim of LIBERO's small white
    bowl from a box drawn tight around it)."""
    H, W = init.shape
    x0, y0, x1, y1 = box
    g = max(4, int(np.ceil(0.25 * max(x1 - x0, y1 - y0))))
    win = (slice(max(0, y0 - g), min(H, y1 + g)), slice(max(0, x0 - g), min(W, x1 + g)))
    out = np.zeros((H, W), bool)
    out[win] = grabcut(image[win], init[win], seed)
    return out


def object_mask(image: np.ndarray, mark: dict, where: str, label_image: np.ndarray | None = None,
                seed: int = 0, exclude: np.ndarray | None = None) -> np.ndarray:
    """The mask one mark gives on ``image`` (H, W, 3); ``exclude``: pixels known not to be it
    (the rendered robot), which GrabCut takes as surely background."""
    H, W = image.shape[:2]
    if not isinstance(mark, dict) or len(set(mark) & MARK_KEYS) != 1:
        raise MarksError(f"{where}: give exactly one of box, points or label")
    if set(mark) - MARK_KEYS:
        raise MarksError(f"{where}: unknown key {short(sorted(set(mark) - MARK_KEYS)[0])} (a mark is one of "
                         "box, points or label)")
    if "label" in mark:
        if label_image is None:
            raise MarksError(f"{where}: a label needs the frame's label_image (a PNG)")
        v = mark["label"]
        if not isinstance(v, int) or isinstance(v, bool):
            raise MarksError(f"{where}: label must be a whole number, not {short(json.dumps(v))}")
        m = label_image == v
        if not m.any():
            raise MarksError(f"{where}: the label image has no pixel of value {v}")
        return m
    if "box" in mark:
        x0, y0, x1, y1 = _number_list(mark["box"], 4, "box", where)
        if not (0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H):
            raise MarksError(f"{where}: box {mark['box']} is not inside the {W}x{H} image "
                             "(x0 < x1 <= width, y0 < y1 <= height)")
        x0, y0, x1, y1 = int(x0), int(y0), int(np.ceil(x1)), int(np.ceil(y1))
        init = np.full((H, W), cv2.GC_BGD, np.uint8)
        init[y0:y1, x0:x1] = cv2.GC_PR_FGD
        if exclude is not None:
            init[exclude] = cv2.GC_BGD
        if (x1 - x0) < 3 or (y1 - y0) < 3 or x0 == 0 and y0 == 0 and x1 == W and y1 == H:
            return init != cv2.GC_BGD
        if not (init == cv2.GC_PR_FGD).any():  # the robot covers the whole box
            return init != cv2.GC_BGD
        m = _local_grabcut(image, init, (x0, y0, x1, y1), seed)
        return m if m.any() else init != cv2.GC_BGD
    pts = mark["points"]
    if not isinstance(pts, list) or not pts:
        raise MarksError(f"{where}: points must be a non-empty list of [x, y]")
    xy = np.array([_number_list(p, 2, "each point", where) for p in pts])
    if (xy[:, 0] < 0).any() or (xy[:, 0] >= W).any() or (xy[:, 1] < 0).any() or (xy[:, 1] >= H).any():
        bad = next(p for p in pts if not (0 <= p[0] < W and 0 <= p[1] < H))
        raise MarksError(f"{where}: point {bad} is outside the {W}x{H} image")
    xi, yi = xy[:, 0].astype(int), xy[:, 1].astype(int)
    # the object is around its points: probably within a box the points span, grown by half
    pad = max(6, int(0.5 * max(np.ptp(xi), np.ptp(yi))))
    box = (max(0, xi.min() - pad), max(0, yi.min() - pad), xi.max() + pad + 1, yi.max() + pad + 1)
    init = np.full((H, W), cv2.GC_BGD, np.uint8)
    init[box[1]:box[3], box[0]:box[2]] = cv2.GC_PR_FGD
    if exclude is not None:
        init[exclude] = cv2.GC_BGD
    for x, y in zip(xi, yi):
        cv2.circle(init, (int(x), int(y)), 1, int(cv2.GC_FGD), -1)
    return _local_grabcut(image, init, box, seed)


def load_marks(path: str | Path, objects: list[str], image_of, shape: tuple[int, int], episodes: list[str],
               seed: int = 0, robot_mask_of=None) -> list[MarkedFrame]:
    """The marked frames of the JSON file ``path`` for ``objects``; ``image_of(episode, frame)``
    reads a frame of the dataset, ``shape`` its (H, W), ``episodes`` its episode names.
    ``robot_mask_of(episode, frame)``: the robot's rendered mask there (:mod:`track.robot`), if
    known: then the robot is its pixels (its own mark, if any, only checks the calibration) and no
    object's mark takes them."""
    path = Path(path)
    if not path.is_file():
        raise MarksError(f"marks file {path} does not exist")
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise MarksError(f"marks file {path} is not JSON ({str(e).splitlines()[0]})") from None
    if isinstance(data, dict) and "frames" not in data:
        data = {"frames": [data]}
    if isinstance(data, dict) and set(data) != {"frames"}:
        other = sorted(k for k in data if k != "frames")[0]
        raise MarksError(f"{path}: unknown key {short(other)} beside \"frames\"")
    frames = data.get("frames") if isinstance(data, dict) else None
    if not isinstance(frames, list) or not frames or not all(isinstance(f, dict) for f in frames):
        raise MarksError(f"{path}: expected {{\"frames\": [{{\"episode\": ..., \"frame\": ..., \"objects\": {{...}}}}]}}")
    for o in objects:
        try:
            check_name(o)
        except BadNameError as e:
            raise MarksError(str(e)) from None
    out, seen_eps = [], set()
    H, W = shape
    for i, f in enumerate(frames):
        where = f"{path.name}: frame {i + 1}"
        unknown = sorted(set(f) - FRAME_KEYS)
        if unknown:
            raise MarksError(f"{where}: unknown key {short(unknown[0])} (a marked frame has "
                             f"{', '.join(sorted(FRAME_KEYS))})")
        for key in ("episode", "frame"):  # said, not guessed: a typo must not mark another frame
            if key not in f:
                raise MarksError(f"{where}: no \"{key}\" (the marks are on frame \"frame\" of episode \"episode\")")
        ep = f["episode"]
        if ep not in episodes:
            raise MarksError(f"{where}: episode {short(str(ep))} is not in the dataset")
        if ep in seen_eps:
            raise MarksError(f"{where}: episode {ep} is marked twice (one marked frame per episode)")
        seen_eps.add(ep)
        t = f["frame"]
        if not isinstance(t, int) or isinstance(t, bool) or t < 0:
            raise MarksError(f"{where}: frame must be a whole number >= 0, not {short(json.dumps(t))}")
        try:
            image = image_of(ep, t)
        except IndexError:
            raise MarksError(f"{where}: {ep} has no frame {t}") from None
        label_image = None
        if "label_image" in f:
            lp = path.parent / str(f["label_image"])
            if not lp.is_file():  # said here: OpenCV would print a warning of its own first
                raise MarksError(f"{where}: label image {lp} " + ("is not a file" if lp.exists() else "does not exist"))
            label_image = cv2.imread(str(lp), cv2.IMREAD_UNCHANGED)
            if label_image is None:
                raise MarksError(f"{where}: label image {lp} cannot be read as an image")
            if label_image.ndim == 3:
                raise MarksError(f"{where}: label image {lp} must be single-channel (one value per object)")
            if label_image.shape != (H, W):
                raise MarksError(f"{where}: label image {lp} is {label_image.shape[1]}x{label_image.shape[0]}, "
                                 f"the dataset's images {W}x{H}")
        marks = f.get("objects")
        if not isinstance(marks, dict):
            raise MarksError(f"{where}: \"objects\" must map each object's name to its mark")
        missing = [o for o in objects if o not in marks]
        if missing:
            raise MarksError(f"{where}: no mark for object {missing[0]} (every object named with --objects "
                             "needs a box, points or a label)")
        extra = [o for o in marks if o not in objects]
        if extra:
            raise MarksError(f"{where}: a mark for {short(str(extra[0]))}, which --objects does not name "
                             f"({', '.join(objects)})")
        labels = np.zeros((H, W), np.int8)
        rendered = robot_mask_of(ep, t) if robot_mask_of is not None else None
        for k, o in enumerate(objects):
            m = object_mask(image, marks[o], f"{where}: {o}", label_image, seed, exclude=rendered)
            labels[m & (labels == 0)] = k + 1
        robot = ROBOT in f or rendered is not None
        robot_box = None
        if ROBOT in f:
            m = object_mask(image, f[ROBOT], f"{where}: robot", label_image, seed)
            box = f[ROBOT].get("box") if isinstance(f[ROBOT], dict) else None
            ys, xs = np.nonzero(m)
            robot_box = (tuple(int(np.ceil(v)) if i > 1 else int(v) for i, v in enumerate(box)) if box is not None
                         else (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1))
            if rendered is None:
                labels[m & (labels == 0)] = len(objects) + 1
        if rendered is not None:
            from track.robot import check_against_box

            if robot_box is not None:
                check_against_box(rendered, robot_box, where)
            labels[labels == len(objects) + 1] = 0
            labels[rendered] = len(objects) + 1
        # an object's pixels go to the first mark that covers them: a box as large as the scene
        # leaves the later ones (or the background) nothing to track from
        for k, o in enumerate([*objects, *([ROBOT] if robot and rendered is None else [])]):
            if not (labels == k + 1).any():
                raise MarksError(f"{where}: {o} keeps no pixel of its own: the marks before it cover it "
                                 "(a mark outlines one object or boxes it, not the scene)")
        if not (labels == 0).any():
            raise MarksError(f"{where}: the marks leave no background: together they cover the whole image "
                             "(a mark outlines one object or boxes it, not the scene)")
        if i > 0 and robot != out[0].robot:
            raise MarksError(f"{where}: mark the robot on every frame or on none")
        out.append(MarkedFrame(ep, t, labels, list(objects), robot, robot_box))
    return out
