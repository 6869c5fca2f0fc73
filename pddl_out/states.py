"""What state the user means: goals and initial states from text, graph nodes, dataset frames or images."""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from pddl_out.goal import GoalError, describe, resolve
from sim.layout import robot_ids
from sim.names import short
from symbolize.graph import SymbolicGraph

_FRAME = re.compile(r"^(demo_\d+):(\d+)$")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")


def read_image(path: str | Path, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """An RGB image (H, W, 3) uint8; ``shape`` is what the dataset's images look like."""
    path = Path(path)
    if not path.is_file():
        raise GoalError(f"image {path}: no such file")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise GoalError(f"image {path}: not a readable image")
    if img.dtype != np.uint8:
        raise GoalError(f"image {path} has {img.dtype} pixels; an 8-bit RGB image is needed")
    channels = 1 if img.ndim == 2 else img.shape[2]
    if shape is not None and (img.shape[:2] != tuple(shape[:2]) or channels != 3):
        raise GoalError(f"image {path} is {img.shape[1]}x{img.shape[0]} with {channels} channel(s); "
                        f"the dataset's images are {shape[1]}x{shape[0]} RGB")
    if channels != 3:
        raise GoalError(f"image {path} has {channels} channel(s); an RGB image is needed")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def companion_segmentation(path: str | Path, shape: tuple[int, ...] | None = None) -> np.ndarray | None:
    """``X.seg.npy`` or ``X.seg.png`` (16-bit instance ids) beside image ``X.png``, if present;
    ``shape`` is the image's (H, W), which the segmentation must match."""
    path = Path(path)
    stem = path.with_suffix("")
    npy, png = Path(f"{stem}.seg.npy"), Path(f"{stem}.seg.png")
    if npy.is_file():
        seg_path = npy
        try:
            seg = np.load(npy, allow_pickle=False)
        except (ValueError, OSError, EOFError) as e:
            raise GoalError(f"segmentation {npy}: not a readable .npy array ({str(e).splitlines()[0][:80]})") from None
    elif png.is_file():
        seg_path = png
        seg = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
        if seg is None:
            raise GoalError(f"segmentation {png}: not a readable image")
    else:
        return None
    if not isinstance(seg, np.ndarray) or seg.ndim != 2 or seg.dtype.kind not in "iu":
        raise GoalError(f"segmentation {seg_path} is {getattr(seg, 'dtype', type(seg).__name__)} "
                        f"{getattr(seg, 'shape', '')}; expected one channel of integer instance ids (H, W)")
    if shape is not None and seg.shape != tuple(shape[:2]):
        raise GoalError(f"segmentation {seg_path} is {seg.shape[1]}x{seg.shape[0]}, its image {shape[1]}x{shape[0]}")
    if seg.size and (seg.max() >= 2 ** 15 or seg.min() < 0):
        raise GoalError(f"segmentation {seg_path} has instance ids outside 0..32767")
    return seg.astype(np.int16)


def write_image(path: str | Path, rgb: np.ndarray, segmentation: np.ndarray | None = None) -> None:
    """Write an RGB image (and its segmentation as ``X.seg.png``) for use as ``--goal-image``."""
    path = Path(path)
    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if segmentation is not None:
        cv2.imwrite(f"{path.with_suffix('')}.seg.png", segmentation.astype(np.uint16))


class StateResolver:
    """Turns user input into assignments of object states for one run.

    ``labeler``, ``frames`` and ``play`` are needed only for dataset frames and images.
    """

    def __init__(self, graph: SymbolicGraph, aliases: dict[str, dict[str, str]] | None = None, labeler=None,
                 frames: tuple[list[str], dict[str, np.ndarray]] | None = None, play=None):
        self.graph = graph
        self.aliases = aliases or {}
        self.states = {o: list(i.states) for o, i in graph.objects.items()}
        self.labeler = labeler
        self.frames = frames
        self.play = play
        self._segmenter = None

    # ------------------------------------------------------------------ sources
    def from_text(self, text: str, what: str = "goal") -> dict[str, str]:
        return resolve(text, self.states, self.aliases, what)

    def from_frame(self, episode: str, t: int) -> dict[str, str]:
        if self.frames is None:
            raise GoalError("frame states need the run's symbols/frames.npz")
        objects, labels = self.frames
        if episode not in labels:
            raise GoalError(f"no episode {episode!r} in the symbolized data ({len(labels)} episodes)")
        T = len(labels[episode])
        if not 0 <= t < T:
            raise GoalError(f"{episode} has frames 0..{T - 1}, not {t}")
        codes = labels[episode][t]
        missing = [o for o, c in zip(objects, codes) if c < 0]
        if missing:
            raise GoalError(f"{episode}:{t} does not show the {', '.join(missing)}, so its state is unknown")
        return {o: self.states[o][c] for o, c in zip(objects, codes)}

    def segmenter(self):
        if self._segmenter is None:
            if self.play is None:
                raise GoalError("an image without a segmentation file needs the run's play data to learn masks")
            from symbolize.segmenter import PixelSegmenter

            self._segmenter = PixelSegmenter(self.play.segmentation_ids).fit(self.play)
        return self._segmenter

    def from_image(self, path: str | Path, image: np.ndarray | None = None,
                   segmentation: np.ndarray | None = None) -> dict[str, str]:
        """States of an image: masks from its segmentation (given, ``X.seg.png``/``X.seg.npy``
        beside it, or learned from the dataset), then the symbolizer's labeler."""
        if self.labeler is None:
            raise GoalError("image states need the run's symbols/labeler.npz")
        shape = self.play.images(self.play.episodes[0], slice(0, 1)).shape[1:] if self.play is not None else None
        if image is None:
            image = read_image(path, shape)
        if segmentation is None and path is not None:
            segmentation = companion_segmentation(path, image.shape)
        objects = self.labeler.objects
        if segmentation is not None:
            ids = self.play.segmentation_ids if self.play is not None else None
            if ids is None:
                raise GoalError("a segmentation needs the dataset's segmentation_ids")
            masks = {o: segmentation == ids[o] for o in objects}
            robot = robot_ids(ids, objects)
            robot = np.isin(segmentation, robot) if robot else None
        else:
            masks, robot = self.segmenter().masks(image, objects)
        states = self.labeler.label_image(image, masks, robot)
        missing = [o for o, s in states.items() if s is None]
        if missing:
            raise GoalError(f"image {path}: the {', '.join(missing)} cannot be seen, so its state is unknown")
        return states

    # ------------------------------------------------------------------ goals and initial states
    def goal(self, text: str | None = None, image: str | None = None) -> dict[str, str]:
        if (text is None) == (image is None):
            raise GoalError("give a goal either as an expression (--goal) or as an image (--goal-image)")
        goal = self.from_text(text) if text is not None else self.from_image(image)
        return goal

    def default_init(self) -> dict[str, str]:
        """Where the data starts: the first keyframe of the first episode."""
        kf = self.graph.keyframes
        return dict(self.graph.node(kf[0].node).state if kf else self.graph.nodes[0].state)

    def init(self, spec: str | None) -> dict[str, str]:
        """``n3`` (a node), ``demo_0:118`` (a dataset frame), ``IMAGE.png`` or a full assignment."""
        if spec is None:
            return self.default_init()
        spec = spec.strip()
        if re.fullmatch(r"n\d+", spec):
            try:
                return dict(self.graph.node(spec).state)
            except KeyError:
                raise GoalError(f"--init {spec}: no such node; nodes are n0..n{len(self.graph.nodes) - 1}") from None
        m = _FRAME.match(spec)
        if m:
            return self.from_frame(m.group(1), int(m.group(2)))
        if spec.lower().endswith(IMAGE_SUFFIXES):
            return self.from_image(spec)
        state = self.from_text(spec, what="initial state")
        missing = [o for o in self.states if o not in state]
        if missing:
            raise GoalError(f"initial state {short(spec)} leaves out {', '.join(missing)}; it must give every object's state")
        return state

    def describe(self, assignment: dict[str, str]) -> str:
        return describe(assignment, self.aliases)
