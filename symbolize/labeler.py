"""The state labeler: features -> normalization -> per-object KNN, saved as ``symbols/labeler.npz``.

It labels dataset frames, and any new image of the scene (a goal image) given its object masks,
with the same states the symbolizer discovered.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from symbolize.features import get_extractor
from symbolize.normalize import BlockNormalizer
from symbolize.npzio import npz_bytes
from symbolize.states import StateLabeler


@dataclass
class Labeler:
    objects: list[str]
    states: dict[str, list[str]]
    features: str  # extractor spec
    normalizers: dict[str, BlockNormalizer]
    train: dict[str, tuple[np.ndarray, np.ndarray]]  # normalized keyframe features and labels
    knn_k: int = 5

    def __post_init__(self) -> None:
        self._knn = StateLabeler(self.train, self.knn_k)
        self._extractor = None

    # ------------------------------------------------------------------ labeling
    def normalize(self, raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {o: self.normalizers[o](raw[o]) for o in self.objects}

    def predict_normalized(self, feats: dict[str, np.ndarray]) -> np.ndarray:
        """``(T, K) int16`` state indices (-1 where an object is not visible)."""
        return np.stack([self._knn.predict(o, feats[o]) for o in self.objects], 1).astype(np.int16)

    def predict(self, raw: dict[str, np.ndarray]) -> np.ndarray:
        return self.predict_normalized(self.normalize(raw))

    def extractor(self):
        if self._extractor is None:
            self._extractor = get_extractor(self.features)
        return self._extractor

    def label_image(self, image: np.ndarray, masks: dict[str, np.ndarray],
                    robot: np.ndarray | None = None) -> dict[str, str | None]:
        """Object states of one RGB image (H, W, 3) given each object's mask (H, W)."""
        from symbolize.features.embedded import EmbeddedFeatures

        ex = self.extractor()
        raw = {}
        for o in self.objects:
            m = masks[o][None]
            rob = None if robot is None else robot[None]
            if isinstance(ex, EmbeddedFeatures):
                others = [masks[q][None] for q in self.objects if q != o]
                raw[o] = ex.extract(image[None], m, rob, others)
            else:
                raw[o] = ex.extract(image[None], m, rob)
        codes = self.predict(raw)[0]
        return {o: (self.states[o][c] if c >= 0 else None) for o, c in zip(self.objects, codes)}

    def state_names(self, codes: np.ndarray) -> dict[str, str | None]:
        return {o: (self.states[o][c] if c >= 0 else None) for o, c in zip(self.objects, codes)}

    # ------------------------------------------------------------------ persistence
    def to_bytes(self) -> bytes:
        arrays: dict[str, np.ndarray] = {
            "meta": np.array(json.dumps({"objects": self.objects, "states": self.states,
                                         "features": self.features, "knn_k": self.knn_k}))}
        for o in self.objects:
            arrays.update(self.normalizers[o].to_arrays(f"{o}/norm_"))
            X, y = self.train[o]
            arrays[f"{o}/X"] = X
            arrays[f"{o}/y"] = y
        return npz_bytes(arrays)

    @classmethod
    def from_file(cls, path) -> "Labeler":
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            objects = meta["objects"]
            return cls(objects, meta["states"], meta["features"],
                       {o: BlockNormalizer.from_arrays(z, f"{o}/norm_") for o in objects},
                       {o: (z[f"{o}/X"], z[f"{o}/y"]) for o in objects}, int(meta["knn_k"]))
