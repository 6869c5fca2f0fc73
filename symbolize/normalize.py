"""Feature normalization fitted on the whole dataset (never on ground truth).

Each block of a feature vector is centred on the dataset mean and scaled so that its total
variance is one, then weighted.  After this, cosine similarity compares the ways in which frames
differ from the average frame, and every block has its say whatever its dimension.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symbolize.features.base import Block


@dataclass
class BlockNormalizer:
    mean: np.ndarray  # (D,)
    scale: np.ndarray  # (D,) per-dimension divisor (block std / block weight)

    @classmethod
    def fit(cls, X: np.ndarray, blocks: list[Block]) -> "BlockNormalizer":
        X = X[~np.isnan(X).any(1)]
        if len(X) == 0:
            raise ValueError("no valid feature rows to normalize")
        mean = X.mean(0)
        var = X.var(0)
        scale = np.ones(X.shape[1])
        for b in blocks:
            s = float(np.sqrt(var[b.start:b.stop].sum()))
            scale[b.start:b.stop] = (s if s > 1e-12 else 1.0) / max(b.weight, 1e-12)
        return cls(mean.astype(np.float64), scale.astype(np.float64))

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return ((X - self.mean) / self.scale).astype(np.float32)

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {f"{prefix}mean": self.mean, f"{prefix}scale": self.scale}

    @classmethod
    def from_arrays(cls, arrays, prefix: str) -> "BlockNormalizer":
        return cls(np.asarray(arrays[f"{prefix}mean"]), np.asarray(arrays[f"{prefix}scale"]))


def cosine_consecutive(Y: np.ndarray) -> np.ndarray:
    """cos(f_t, f_{t+1}) for t = 0..T-2; pairs with an invisible frame (NaN) count as 0."""
    a, b = Y[:-1], Y[1:]
    num = (a * b).sum(1)
    den = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = num / den
    return np.nan_to_num(c, nan=0.0).astype(np.float64)
