"""Object masks for images that come without segmentation (a goal image from a camera).

A per-pixel classifier (extremely randomized trees on color and image position) learned from the
dataset's own instance segmentation: the camera is fixed, so color and place tell objects apart.
It stands behind the same interface as the dataset's tracks, so a real segmenter (SAM2, say) can
take its place.
"""

from __future__ import annotations

import cv2
import numpy as np
from sklearn.ensemble import ExtraTreesClassifier

from sim.layout import robot_ids
from sim.playdata import PlayData


def _pixel_features(image: np.ndarray) -> np.ndarray:
    H, W, _ = image.shape
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    ys, xs = np.mgrid[0:H, 0:W]
    return np.concatenate([image.reshape(-1, 3), hsv.reshape(-1, 3),
                           (xs.reshape(-1, 1) * 255 // W), (ys.reshape(-1, 1) * 255 // H)], 1).astype(np.uint8)


class PixelSegmenter:
    """Predicts the instance id of every pixel; ``fit`` on a dataset, ``masks`` on an image."""

    def __init__(self, ids: dict[str, int], n_frames: int = 160, pixels_per_frame: int = 1500, seed: int = 0):
        self.ids = dict(ids)
        self.n_frames = n_frames
        self.pixels_per_frame = pixels_per_frame
        self.seed = seed
        self.model: ExtraTreesClassifier | None = None
        self.image_shape: tuple[int, int, int] | None = None

    def fit(self, play: PlayData) -> "PixelSegmenter":
        rng = np.random.default_rng(self.seed)
        eps = play.episodes
        picks = [(eps[int(rng.integers(len(eps)))], None) for _ in range(self.n_frames)]
        X, y = [], []
        for ep, _ in picks:
            t = int(rng.integers(play.num_samples(ep)))
            img = play.image(ep, t)
            seg = play.segmentation(ep, slice(t, t + 1))[0]
            self.image_shape = img.shape
            f = _pixel_features(img)
            labels = seg.reshape(-1)
            # sample small objects as often as big ones
            idx = []
            for v in np.unique(labels):
                pool = np.nonzero(labels == v)[0]
                idx.append(rng.choice(pool, min(len(pool), self.pixels_per_frame // 6), replace=False))
            idx = np.concatenate(idx)
            X.append(f[idx])
            y.append(labels[idx])
        self.model = ExtraTreesClassifier(n_estimators=24, min_samples_leaf=2, n_jobs=1, random_state=self.seed)
        self.model.fit(np.concatenate(X), np.concatenate(y))
        return self

    def predict(self, image: np.ndarray) -> np.ndarray:
        H, W, _ = image.shape
        return self.model.predict(_pixel_features(image)).reshape(H, W).astype(np.int16)

    def masks(self, image: np.ndarray, objects: list[str]) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
        """``({object: (H, W) bool}, robot mask)``, cleaned of speckles by a small opening."""
        seg = self.predict(image)
        k = np.ones((3, 3), np.uint8)

        def clean(m):
            return cv2.morphologyEx(m.astype(np.uint8), cv2.MORPH_OPEN, k).astype(bool)

        masks = {o: clean(seg == self.ids[o]) for o in objects}
        robot = robot_ids(self.ids, objects)
        robot = clean(np.isin(seg, robot)) if robot else None
        return masks, robot
