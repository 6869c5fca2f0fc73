"""The feature-extractor interface and the object-centric crop shared by extractors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np


@dataclass(frozen=True)
class Block:
    """A named slice of a feature vector, normalized as a unit (see :mod:`symbolize.normalize`)."""

    name: str
    start: int
    stop: int
    weight: float = 1.0


class FeatureExtractor(Protocol):
    """Turns object-centric views of frames into feature vectors."""

    #: short identifier, part of the feature-cache key
    name: str

    def fingerprint(self) -> str:
        """Identifies the extractor and all of its settings (cache key)."""

    def blocks(self) -> list[Block]:
        """How the feature vector is divided into blocks."""

    def extract(self, images: np.ndarray, mask: np.ndarray, robot: np.ndarray | None) -> np.ndarray:
        """``(T, D) float32`` features of one object in ``images`` (T, H, W, 3) uint8, given its
        ``mask`` (T, H, W) bool and the robot's mask; rows of frames where the object is not
        visible are NaN."""


def bboxes(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame bounding boxes ``(T, 4)`` as x0, y0, x1, y1 (exclusive) and visibility ``(T,)``."""
    rows = mask.any(axis=2)
    cols = mask.any(axis=1)
    visible = rows.any(axis=1)
    H, W = mask.shape[1:]
    y0 = rows.argmax(axis=1)
    y1 = H - rows[:, ::-1].argmax(axis=1)
    x0 = cols.argmax(axis=1)
    x1 = W - cols[:, ::-1].argmax(axis=1)
    return np.stack([x0, y0, x1, y1], 1), visible


def square_crop(image: np.ndarray, box: np.ndarray, scale: float, size: int, min_side: int = 8) -> np.ndarray:
    """Square crop around ``box``, ``scale`` times its longer side (so it shows the surroundings),
    padded by edge replication where it leaves the image, resized to ``size`` x ``size``."""
    x0, y0, x1, y1 = (int(v) for v in box)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    side = max(min_side, int(round(max(x1 - x0, y1 - y0) * scale)))
    a0, b0 = int(round(cx - side / 2)), int(round(cy - side / 2))
    H, W = image.shape[:2]
    pad = max(0, -a0, -b0, a0 + side - W, b0 + side - H)
    if pad:
        image = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
        a0, b0 = a0 + pad, b0 + pad
    crop = image[b0:b0 + side, a0:a0 + side]
    interp = cv2.INTER_AREA if side > size else cv2.INTER_LINEAR
    return cv2.resize(crop, (size, size), interpolation=interp)
